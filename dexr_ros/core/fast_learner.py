"""The fast learner: the reference Learner's arithmetic with every agent's networks stacked.

dexr's four critics (ext q1, q2, int q1, q2) and their targets are one 4-member StackedMLP, its
two actors one 2-member stack, so a learner step is a few batched matmuls instead of dozens of
small ones, with one fused Adam per network kind. The losses are sums of independent
per-agent losses, so each agent's gradients (and Adam's element-wise steps) are those of the
reference; tests check the parameters after N updates against algorithms.Learner.
"""
import torch

from .algorithms import spec_of
from .config import validated_beta
from .intrinsic import make_intrinsic
from .networks import Actor, TwinCritic
from .stacked import StackedMLP


def _adam(params, lr):
    try:
        return torch.optim.Adam(params, lr=lr, fused=True)
    except (RuntimeError, TypeError):  # a torch without fused CPU Adam
        return torch.optim.Adam(params, lr=lr, foreach=True)


class AgentView:
    """What evaluation and acting need of one agent: act() and q_value(), on the stacks."""

    def __init__(self, learner, index):
        self.learner, self.index = learner, index
        self.actor = learner.actor_modules[learner.names[index]]

    @torch.no_grad()
    def act(self, obs):
        """The deterministic action (collection noise is ActingPolicy's job)."""
        return self.actor(torch.as_tensor(obs, dtype=torch.float32).unsqueeze(0))[0].numpy()

    @torch.no_grad()
    def q_value(self, obs, action):
        x = torch.cat([torch.as_tensor(obs, dtype=torch.float32),
                       torch.as_tensor(action, dtype=torch.float32)], dim=-1)
        i = 2 * self.index
        q = self.learner.critic(x.unsqueeze(0).expand(2, -1, -1), members=slice(i, i + 2))
        return q.squeeze(-1).min(dim=0).values


class FastLearner:
    def __init__(self, obs_dim, act_dim, max_action, cfg):
        cfg.validate()
        self.cfg, td3 = cfg, cfg.td3
        self.spec = spec_of(cfg.algorithm)
        self.names = list(self.spec.agents)
        self.beta = float(cfg.beta)
        n = len(self.names)
        # Reference modules first, so the stacks start from exactly the reference's init.
        ref_actors = [Actor(obs_dim, act_dim, td3.hidden, max_action) for _ in self.names]
        ref_critics = [TwinCritic(obs_dim, act_dim, td3.hidden) for _ in self.names]
        self.max_action = ref_actors[0].max_action
        self.actor = StackedMLP(n, obs_dim, td3.hidden, act_dim)
        self.critic = StackedMLP(2 * n, obs_dim + act_dim, td3.hidden, 1)
        self.actor.load_members([a.net for a in ref_actors])
        self.critic.load_members([q for c in ref_critics for q in (c.q1, c.q2)])
        self.actor_target = StackedMLP(n, obs_dim, td3.hidden, act_dim)
        self.critic_target = StackedMLP(2 * n, obs_dim + act_dim, td3.hidden, 1)
        self.actor_target.load_state_dict(self.actor.state_dict())
        self.critic_target.load_state_dict(self.critic.state_dict())
        for p in (*self.actor_target.parameters(), *self.critic_target.parameters()):
            p.requires_grad_(False)
        self.actor_opt = _adam(self.actor.parameters(), td3.lr)
        self.critic_opt = _adam(self.critic.parameters(), td3.lr)
        # Reference-format actors for acting and the weights topic, refreshed after each
        # actor step (135k floats per dexr refresh: tens of microseconds).
        self.actor_modules = dict(zip(self.names, ref_actors))
        self.agents = {name: AgentView(self, i) for i, name in enumerate(self.names)}
        self.intrinsic = (make_intrinsic(obs_dim, act_dim, cfg.intrinsic)
                          if self.spec.uses_intrinsic else None)
        self.ext_mask = torch.tensor([name == 'ext' for name in self.names])
        self.updates = 0

    def set_beta(self, beta):
        self.beta = validated_beta(beta)

    def actors(self):
        return self.actor_modules

    def _sync_actor_modules(self):
        for i, name in enumerate(self.names):
            self.actor.export_member(i, self.actor_modules[name].net)

    def _policy(self, net, obs, n):
        return self.max_action * torch.tanh(net(obs.unsqueeze(0).expand(n, -1, -1)))

    def update(self, batch):
        td3, n, metrics = self.cfg.td3, len(self.names), {}
        b = batch.obs.shape[0]
        if self.intrinsic is not None:
            bonus = self.intrinsic.reward(batch.obs, batch.action, batch.next_obs)
            metrics['intrinsic_reward'] = bonus.mean()
            # Eq. 6 for ext (r), Eq. 7 for int (r + beta * b): one row per agent.
            int_reward = batch.reward + self.beta * bonus
            rewards = torch.stack([batch.reward if name == 'ext' else int_reward
                                   for name in self.names])
        else:
            rewards = batch.reward.unsqueeze(0)
        self.updates += 1

        with torch.no_grad():
            # Target policy smoothing, one draw per agent in agent order (as the reference).
            noise = torch.stack([torch.randn_like(batch.action) for _ in self.names])
            noise = (noise * td3.policy_noise).clamp(-td3.noise_clip, td3.noise_clip)
            next_action = (self._policy(self.actor_target, batch.next_obs, n)
                           + noise * self.max_action).clamp(-self.max_action, self.max_action)
            # Clipped double Q: each agent's two target critics see its own next action.
            x_next = torch.cat([batch.next_obs.unsqueeze(0).expand(2 * n, -1, -1),
                                next_action.repeat_interleave(2, dim=0)], dim=-1)
            tq = self.critic_target(x_next).view(n, 2, b).min(dim=1).values
            target = rewards + batch.not_done * td3.gamma * tq                # [n, b]

        x = torch.cat([batch.obs, batch.action], dim=-1).unsqueeze(0).expand(2 * n, -1, -1)
        q = self.critic(x).view(n, 2, b)
        critic_losses = (q - target.unsqueeze(1)).pow(2).mean(dim=2).sum(dim=1)   # [n]
        self.critic_opt.zero_grad(set_to_none=True)
        critic_losses.sum().backward()
        self.critic_opt.step()
        q_mean, target_mean = q.detach()[:, 0].mean(dim=1), target.mean(dim=1)
        for i, name in enumerate(self.names):
            metrics[f'{name}/critic_loss'] = critic_losses[i].detach()
            metrics[f'{name}/q'] = q_mean[i]
            metrics[f'{name}/target'] = target_mean[i]

        if self.updates % td3.policy_delay == 0:
            # Delayed policy updates: each actor ascends its own agent's Q1.
            a = self._policy(self.actor, batch.obs, n)
            xq = torch.cat([batch.obs.unsqueeze(0).expand(n, -1, -1), a], dim=-1)
            q1 = self.critic(xq, members=slice(0, 2 * n, 2))   # a view: no copy of weights
            actor_losses = -q1.view(n, b).mean(dim=1)
            self.actor_opt.zero_grad(set_to_none=True)
            actor_losses.sum().backward()
            self.actor_opt.step()
            with torch.no_grad():
                torch._foreach_lerp_(list(self.critic_target.parameters()),
                                     list(self.critic.parameters()), td3.tau)
                torch._foreach_lerp_(list(self.actor_target.parameters()),
                                     list(self.actor.parameters()), td3.tau)
            self._sync_actor_modules()
            for i, name in enumerate(self.names):
                metrics[f'{name}/actor_loss'] = actor_losses[i].detach()

        if self.intrinsic is not None:
            k = max(1, int(round(self.cfg.intrinsic.batch_fraction * b)))
            part = batch.head(k)
            metrics.update(self.intrinsic.update(part.obs, part.action, part.next_obs))
        return metrics

    # --- checkpoints and comparison with the reference ---------------------------------------
    def state_dict(self):
        state = {'impl': 'fast', 'names': self.names, 'beta': self.beta, 'updates': self.updates}
        for key in ('actor', 'critic', 'actor_target', 'critic_target', 'actor_opt',
                    'critic_opt'):
            state[key] = getattr(self, key).state_dict()
        if self.intrinsic is not None:
            state['intrinsic'] = self.intrinsic.state_dict()
            state['intrinsic_opt'] = self.intrinsic.optimizer.state_dict()
        return state

    def load_state_dict(self, state):
        for key in ('actor', 'critic', 'actor_target', 'critic_target', 'actor_opt',
                    'critic_opt'):
            getattr(self, key).load_state_dict(state[key])
        if self.intrinsic is not None:
            self.intrinsic.load_state_dict(state['intrinsic'])
            self.intrinsic.optimizer.load_state_dict(state['intrinsic_opt'])
        self.beta, self.updates = float(state['beta']), int(state['updates'])
        self._sync_actor_modules()

    @torch.no_grad()
    def load_reference(self, ref):
        """Start from a reference Learner's exact parameters (for equivalence tests)."""
        agents = [ref.agents[name] for name in self.names]
        self.actor.load_members([a.actor.net for a in agents])
        self.critic.load_members([q for a in agents for q in (a.critic.q1, a.critic.q2)])
        self.actor_target.load_members([a.actor_target.net for a in agents])
        self.critic_target.load_members([q for a in agents
                                         for q in (a.critic_target.q1, a.critic_target.q2)])
        if self.intrinsic is not None:
            self.intrinsic.load_state_dict(ref.intrinsic.state_dict())
        self._sync_actor_modules()
