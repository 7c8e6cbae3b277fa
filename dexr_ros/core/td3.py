"""One TD3 agent (Fujimoto et al. 2018) whose update takes the reward to regress on.

The reward is an argument so one class serves both of DEXR's agents: ext gets r (Eq. 6) and
int gets r + beta * b(s, a, s') (Eq. 7). The agent does no I/O; update returns a metrics dict
of detached tensors (no host sync in the hot loop).
"""
import copy

import torch
import torch.nn.functional as F

from .actor_loss import actions, actor_losses
from .config import ActorLossConfig
from .networks import Actor, TwinCritic


def polyak_update(params, target_params, tau):
    with torch.no_grad():
        torch._foreach_lerp_(list(target_params), list(params), tau)


class TD3Agent:
    def __init__(self, obs_dim, act_dim, max_action, cfg, actor_loss=ActorLossConfig()):
        self.cfg = cfg
        self.actor_loss = actor_loss          # remedies of its actor's update (issue 46)
        self.actor = Actor(obs_dim, act_dim, cfg.hidden, max_action,
                           layer_norm=actor_loss.trunk == 'layernorm')
        self.critic = TwinCritic(obs_dim, act_dim, cfg.hidden)
        self.actor_target = copy.deepcopy(self.actor)
        self.critic_target = copy.deepcopy(self.critic)
        for p in list(self.actor_target.parameters()) + list(self.critic_target.parameters()):
            p.requires_grad_(False)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.lr)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=cfg.lr)
        self.max_action = self.actor.max_action
        self.updates = 0

    @torch.no_grad()
    def act(self, obs, noise_scale=0.0, generator=None):
        """Deterministic action, plus Gaussian collection noise (x max_action) when asked."""
        a = self.actor(torch.as_tensor(obs, dtype=torch.float32).unsqueeze(0))[0]
        if noise_scale > 0.0:
            eps = torch.randn(a.shape, generator=generator)
            a = (a + noise_scale * self.max_action * eps).clamp(-self.max_action, self.max_action)
        return a.numpy()

    def update(self, batch, reward):
        cfg = self.cfg
        self.updates += 1
        with torch.no_grad():
            # Target policy smoothing: clipped noise on the target action.
            noise = (torch.randn_like(batch.action) * cfg.policy_noise).clamp(
                -cfg.noise_clip, cfg.noise_clip) * self.max_action
            next_action = (self.actor_target(batch.next_obs) + noise).clamp(
                -self.max_action, self.max_action)
            # Clipped double Q target (Eq. 6 / Eq. 7 with the reward given).
            tq1, tq2 = self.critic_target(batch.next_obs, next_action)
            target = reward + batch.not_done * cfg.gamma * torch.min(tq1, tq2)

        q1, q2 = self.critic(batch.obs, batch.action)
        critic_loss = F.mse_loss(q1, target) + F.mse_loss(q2, target)
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_opt.step()
        metrics = {'critic_loss': critic_loss.detach(), 'q': q1.detach().mean(),
                   'target': target.mean()}

        # Delayed policy updates.
        if self.updates % cfg.policy_delay == 0:
            u = self.actor.net(batch.obs)                   # pre-tanh: what saturates
            a = actions(u, self.max_action, self.actor_loss)
            actor_loss = actor_losses(self.critic.q1_only(batch.obs, a), u, self.actor_loss)
            self.actor_opt.zero_grad(set_to_none=True)
            actor_loss.backward()
            self.actor_opt.step()
            polyak_update(self.critic.parameters(), self.critic_target.parameters(), cfg.tau)
            polyak_update(self.actor.parameters(), self.actor_target.parameters(), cfg.tau)
            metrics['actor_loss'] = actor_loss.detach()
        return metrics

    @torch.no_grad()
    def q_value(self, obs, action):
        q1, q2 = self.critic(torch.as_tensor(obs, dtype=torch.float32),
                             torch.as_tensor(action, dtype=torch.float32))
        return torch.min(q1, q2)

    def state_dict(self):
        return {'actor': self.actor.state_dict(), 'critic': self.critic.state_dict(),
                'actor_target': self.actor_target.state_dict(),
                'critic_target': self.critic_target.state_dict(),
                'actor_opt': self.actor_opt.state_dict(),
                'critic_opt': self.critic_opt.state_dict(), 'updates': self.updates}

    def load_state_dict(self, state):
        for name in ('actor', 'critic', 'actor_target', 'critic_target', 'actor_opt',
                     'critic_opt'):
            getattr(self, name).load_state_dict(state[name])
        self.updates = int(state['updates'])
