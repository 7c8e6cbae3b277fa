"""K independent runs of one shape trained as one stacked computation (a population).

Member k is a complete run: its own networks, targets, Adam moments, intrinsic model, beta and
random streams. Every network kind is one StackedMLP whose leading dimension is
(member, agent[, twin]): for dexr's critics slot (k * n + i) * 2 + j is member k's agent i's
Q_j. Each member's losses are its own means and the population's loss is their sum, so the
gradients, Adam's element-wise steps and polyak averaging of member k are exactly those of the
same run on its own (test_population.py checks it against single runs, weights to 1e-5).
The single-run fast learner (fast_learner.py) is this class with K = 1.

Precision 'bf16' runs every matmul on bf16 copies of the weights (LowPrecisionCopy) while the
masters, Adam state, losses and targets stay fp32.
"""
import os
import shutil

import torch

from .actor_loss import actions, actor_losses, actor_slots, remedy_slots
from .spec import spec_of
from .config import PRECISIONS, validated_beta
from .intrinsic import make_intrinsic
from .optim import adam, polyak_
from .stacked import LowPrecisionCopy, StackedMLP



def check_same_shape(cfgs):
    """Members may differ in beta only (seeds and schedules live outside the learner)."""
    if len(cfgs) == 0:
        raise ValueError('a population needs at least one member (K = 0)')
    first = cfgs[0]
    for i, c in enumerate(cfgs):
        c.validate()
        for name in ('algorithm', 'impl', 'td3', 'actor', 'intrinsic'):
            if getattr(c, name) != getattr(first, name):
                raise ValueError(f'population members must share their shape: member {i} has '
                                 f'{name}={getattr(c, name)!r}, member 0 has '
                                 f'{getattr(first, name)!r}')


def _slice_state(state, k, members):
    """Member k's part of a stacked module's or optimizer's state (dim 0 is members x slots)."""
    if isinstance(state, dict):
        return {key: _slice_state(v, k, members) for key, v in state.items()}
    if isinstance(state, list):
        return [_slice_state(v, k, members) for v in state]
    if torch.is_tensor(state) and state.dim() > 0:
        s = state.shape[0] // members
        return state[k * s:(k + 1) * s].clone()
    return state


def _merge_states(states):
    """The inverse of _slice_state: members' states joined along dim 0 (scalars from the
    first, e.g. Adam's step count, the same for every member of a lockstep population)."""
    first = states[0]
    if isinstance(first, dict):
        return {key: _merge_states([s[key] for s in states]) for key in first}
    if isinstance(first, list):
        return [_merge_states([s[i] for s in states]) for i in range(len(first))]
    if torch.is_tensor(first) and first.dim() > 0:
        return torch.cat(states, dim=0)
    return first


def has_cxx_compiler():
    """Whether torch.compile's CPU backend (inductor: generated C++) can build here."""
    return any(shutil.which(c) for c in (os.environ.get('CXX', 'g++'), 'g++', 'clang++'))


def compiled(learner, precision):
    """impl 'compiled' (compiled_update.py): the critics', actors' and intrinsic model's
    gradients as compiled functions, backward passes, Adam steps and polyak averaging inside
    (inductor fuses their elementwise work with the forward's). It compiles at the first call
    (tens of seconds)."""
    if not has_cxx_compiler():
        raise ValueError("impl 'compiled' needs a C++ compiler (g++ or clang++) for "
                         "torch.compile's CPU backend, and none is installed; use impl fast")
    import torch._dynamo.config
    # Each learner compiles its own code (it guards on this learner's modules), two pieces
    # and their variants: torch's default limit of 8 lets one process (a grid worker, a
    # benchmark) compile a few learners and run its later ones uncompiled.
    torch._dynamo.config.recompile_limit = max(torch._dynamo.config.recompile_limit, 128)
    from .compiled_update import CompiledUpdate
    return CompiledUpdate(learner, precision)


class PopulationLearner:
    def __init__(self, obs_dim, act_dim, max_action, cfgs, generators=None,
                 noise_generators=None, precision='fp32', device='cpu'):
        """cfgs: one AgentConfig per member. generators: one torch.Generator per member for
        its initialisation (None: the global RNG); noise_generators: one per member for the
        target-smoothing noise (None: the global RNG, in agent order, as the reference)."""
        check_same_shape(cfgs)
        if precision not in PRECISIONS:
            raise ValueError(f'unknown precision {precision!r}; choose from {PRECISIONS}')
        self.cfgs, self.cfg = list(cfgs), cfgs[0]
        self.members = k = len(cfgs)
        td3 = self.cfg.td3
        self.spec = spec_of(self.cfg.algorithm)
        self.names = list(self.spec.agents)
        n = self.n = len(self.names)
        self.device = torch.device(device)
        self.precision = precision
        # float32 for the arithmetic (as a Python float times a float32 tensor is), the
        # values as given for reports (0.001 is not exactly a float32).
        self.beta_values = [validated_beta(c.beta) for c in cfgs]
        self.betas = torch.tensor(self.beta_values, device=self.device)
        self.int_scales = torch.tensor([float(c.int_reward_scale) for c in cfgs],
                                       device=self.device)
        self.max_action = torch.as_tensor(max_action, dtype=torch.float32, device=self.device)
        # The actor slots with a LayerNorm trunk (issue 46's remedy; None: none).
        trunk = (actor_slots(self.names, k, self.cfg.actor.layer_norm_on)
                 if self.cfg.actor.trunk != 'plain' else None)
        self.actor = StackedMLP(k * n, obs_dim, td3.hidden, act_dim, trunk)
        self.critic = StackedMLP(2 * k * n, obs_dim + act_dim, td3.hidden, 1)
        gens = generators if generators is not None else [None] * k
        if len(gens) != k:
            raise ValueError(f'{len(gens)} generators for {k} members')
        for m, g in enumerate(gens):
            # Each member draws its networks from its own stream: actors, then critics.
            self.actor.reset_members(range(m * n, (m + 1) * n), g)
            self.critic.reset_members(range(2 * m * n, 2 * (m + 1) * n), g)
        self.intrinsic = (make_intrinsic(obs_dim, act_dim, self.cfg.intrinsic, k,
                                         generators, precision)
                          if self.spec.uses_intrinsic else None)
        self.actor_target = StackedMLP(k * n, obs_dim, td3.hidden, act_dim, trunk)
        self.critic_target = StackedMLP(2 * k * n, obs_dim + act_dim, td3.hidden, 1)
        self.actor_target.load_state_dict(self.actor.state_dict())
        self.critic_target.load_state_dict(self.critic.state_dict())
        for p in (*self.actor_target.parameters(), *self.critic_target.parameters()):
            p.requires_grad_(False)
        for module in self._modules():
            module.to(self.device)
        if self.intrinsic is not None:
            self.intrinsic.to(self.device)
        self.actor_opt = adam(self.actor.parameters(), td3.lr)
        self.critic_opt = adam(self.critic.parameters(), td3.lr)
        if self.intrinsic is not None and self.device.type != 'cpu':
            self.intrinsic.prepare(None, precision)   # optimizer over the moved parameters
        self.noise_generators = noise_generators
        # The actor slots the update's remedies apply to (None: all; issue 46).
        self.remedy_on = remedy_slots(self.names, k, self.cfg.actor, self.device)
        self.low = None
        # impl compiled casts the masters inside its graphs: no bf16 copies to keep.
        if precision == 'bf16' and self.cfg.impl != 'compiled':
            self.low = {name: LowPrecisionCopy(getattr(self, name))
                        for name in ('actor', 'critic', 'actor_target', 'critic_target')}
        self.updates = 0
        self._update = self._eager_update
        if self.cfg.impl == 'compiled':
            self._update = compiled(self, precision)

    def _modules(self):
        return (self.actor, self.critic, self.actor_target, self.critic_target)

    def net(self, name):
        return self.low[name] if self.low is not None else getattr(self, name)

    def set_beta(self, beta, member=None):
        beta = validated_beta(beta)
        for m in range(self.members) if member is None else [member]:
            self.beta_values[m] = beta
            self.betas[m] = beta

    # --- the update --------------------------------------------------------------------------
    def per_agent(self, x):
        """[K, B, d] -> [K * n, B, d]: every agent of a member sees its member's batch."""
        k, b, d = x.shape
        return x.unsqueeze(1).expand(k, self.n, b, d).reshape(k * self.n, b, d)

    def _policy(self, name, obs):
        return self.max_action * torch.tanh(self.net(name)(self.per_agent(obs)))

    def smoothing_noise(self, shape):
        """[K, n, B, act] target-policy noise, each member from its own stream."""
        if self.noise_generators is None:
            return torch.stack([torch.stack([torch.randn(shape[2:], device=self.device)
                                             for _ in range(shape[1])])
                                for _ in range(shape[0])])
        return torch.stack([torch.randn(shape[1:], generator=g, device=self.device)
                            for g in self.noise_generators])

    def update(self, batch):
        """One gradient step of every member; batch fields are [K, B, ...]. Returns [K] (or
        [K, ...]) detached metrics."""
        self.updates += 1
        # Decided here, not in the compiled code: a Python int read there would be compiled
        # in as a constant, and every new value would recompile it.
        return self._update(batch, self.updates % self.cfg.td3.policy_delay == 0)

    def _eager_update(self, batch, actor_step):
        td3, n, k = self.cfg.td3, self.n, self.members
        b, act_dim = batch.action.shape[1], batch.action.shape[2]
        metrics = {}
        rewards = self._rewards(batch, metrics)

        with torch.no_grad():
            noise = self.smoothing_noise((k, n, b, act_dim)).view(k * n, b, act_dim)
            noise = (noise * td3.policy_noise).clamp(-td3.noise_clip, td3.noise_clip)
            next_action = (self._policy('actor_target', batch.next_obs)
                           + noise * self.max_action).clamp(-self.max_action, self.max_action)
            # Clipped double Q: each agent's two target critics see its own next action.
            x_next = torch.cat([self.per_agent(batch.next_obs).repeat_interleave(2, dim=0),
                                next_action.repeat_interleave(2, dim=0)], dim=-1)
            tq = self.net('critic_target')(x_next).view(k, n, 2, b).min(dim=2).values
            target = rewards + batch.not_done.unsqueeze(1) * td3.gamma * tq         # [K, n, B]

        x = torch.cat([batch.obs, batch.action], dim=-1)
        q = self.net('critic')(self.per_agent(x).repeat_interleave(2, dim=0)).view(k, n, 2, b)
        critic_losses = (q - target.unsqueeze(2)).pow(2).mean(dim=3).sum(dim=2)     # [K, n]
        self.critic_opt.zero_grad(set_to_none=True)
        if self.low is not None:
            self.low['critic'].zero_grad()
        critic_losses.sum().backward()
        if self.low is not None:
            self.low['critic'].push_grads()
        self.critic_opt.step()
        if self.low is not None:
            self.low['critic'].refresh()
        q_mean, target_mean = q.detach()[:, :, 0].mean(dim=2), target.mean(dim=2)
        for i, name in enumerate(self.names):
            metrics[f'{name}/critic_loss'] = critic_losses[:, i].detach()
            metrics[f'{name}/q'] = q_mean[:, i]
            metrics[f'{name}/target'] = target_mean[:, i]

        if actor_step:
            # Delayed policy updates: each actor ascends its own agent's Q1.
            u = self.net('actor')(self.per_agent(batch.obs))              # pre-tanh
            a = actions(u, self.max_action, self.cfg.actor, self.remedy_on)
            xq = torch.cat([self.per_agent(batch.obs), a], dim=-1)
            # Q1's weights detached (a view of them): the gradient reaches the actions only,
            # without the weight gradients TD3 computes for the critic here and throws away.
            q1 = self.net('critic')(xq, members=slice(0, 2 * k * n, 2), detach=True)
            losses = self.actor_losses(q1.view(k, n, b), u.view(k, n, b, -1))
            self.actor_opt.zero_grad(set_to_none=True)
            losses.sum().backward()
            if self.low is not None:
                self.low['actor'].push_grads()
            self.actor_opt.step()
            self._polyak()
            if self.low is not None:
                for name in ('actor', 'actor_target', 'critic_target'):
                    self.low[name].refresh()
            self.after_actor_step()
            for i, name in enumerate(self.names):
                metrics[f'{name}/actor_loss'] = losses[:, i].detach()

        self._train_intrinsic(batch, metrics)
        return metrics

    def actor_losses(self, q1, u):
        """[K, n] each actor's loss from its Q1 [K, n, B] and pre-tanh outputs [K, n, B, act]
        (TD3's -mean Q1, with the run's remedies: core/actor_loss.py)."""
        on = None if self.remedy_on is None else self.remedy_on.view(self.members, self.n)
        return actor_losses(q1, u, self.cfg.actor, on)

    def _rewards(self, batch, metrics):
        """[K, n, B] each agent's reward (the intrinsic reward's mean into metrics)."""
        if self.intrinsic is None:
            return self.agent_rewards(batch.reward)
        bonus = self.intrinsic.reward(batch.obs, batch.action, batch.next_obs)       # [K, B]
        metrics['intrinsic_reward'] = bonus.mean(dim=1)
        return self.agent_rewards(batch.reward, bonus)

    def agent_rewards(self, reward, bonus=None):
        """[K, n, B] from the task's reward [K, B] and the intrinsic reward [K, B] (None:
        td3, one agent on the task's reward)."""
        if bonus is None:
            return reward.unsqueeze(1)
        # Eq. 6 for ext (r), Eq. 7 for int (r + beta * b, times int_reward_scale): one row
        # per agent.
        int_reward = self.int_scales[:, None] * (reward + self.betas[:, None] * bonus)
        return torch.stack([reward if name == 'ext' else int_reward
                            for name in self.names], dim=1)

    def model_batch(self, b):
        """A.1: the model trains every env step on 25% of the batch (of b)."""
        return max(1, int(round(self.cfg.intrinsic.batch_fraction * b)))

    def _train_intrinsic(self, batch, metrics):
        if self.intrinsic is not None:
            m = self.model_batch(batch.obs.shape[1])
            metrics.update(self.intrinsic.update(batch.obs[:, :m], batch.action[:, :m],
                                                 batch.next_obs[:, :m]))

    @torch.no_grad()
    def _polyak(self):
        polyak_(*(list(m.parameters()) for m in (self.critic_target, self.critic,
                                                 self.actor_target, self.actor)),
                self.cfg.td3.tau)

    def after_actor_step(self):
        pass

    # --- acting and evaluation ---------------------------------------------------------------
    @torch.no_grad()
    def act(self, obs, agent_index):
        """Deterministic actions [K, act] of obs [K, obs_dim], member k's agent agent_index[k]
        (fp32 masters)."""
        x = torch.as_tensor(obs, dtype=torch.float32, device=self.device).unsqueeze(1)
        out = self.max_action * torch.tanh(self.actor(self.per_agent(x)))       # [K*n, 1, a]
        out = out.view(self.members, self.n, -1)
        idx = torch.as_tensor(agent_index, device=self.device)
        return out[torch.arange(self.members, device=self.device), idx].cpu().numpy()

    @torch.no_grad()
    def q_value(self, obs, action, agent):
        """min(Q1, Q2) [K, M] of agent `agent` (an index) at obs [K, M, o], action [K, M, a]."""
        x = torch.cat([torch.as_tensor(obs, dtype=torch.float32, device=self.device),
                       torch.as_tensor(action, dtype=torch.float32, device=self.device)], -1)
        slots = torch.tensor([(m * self.n + agent) * 2 + j for m in range(self.members)
                              for j in (0, 1)], device=self.device)
        q = self.critic(x.repeat_interleave(2, dim=0), members=slots)
        return q.view(self.members, 2, -1).min(dim=1).values

    # --- checkpoints: member k in the single-run (K = 1) format ----------------------------
    def member_state_dict(self, k):
        state = {'impl': 'fast', 'names': self.names, 'beta': self.beta_values[k],
                 'updates': self.updates}
        for key in ('actor', 'critic', 'actor_target', 'critic_target', 'actor_opt',
                    'critic_opt'):
            state[key] = _slice_state(getattr(self, key).state_dict(), k, self.members)
        if self.intrinsic is not None:
            state['intrinsic'] = _slice_state(self.intrinsic.state_dict(), k, self.members)
            state['intrinsic_opt'] = _slice_state(self.intrinsic.optimizer.state_dict(), k,
                                                  self.members)
        return state

    def load_member_states(self, states):
        """Every member from its member_state_dict() (a resumed population)."""
        if len(states) != self.members:
            raise ValueError(f'{len(states)} member states for {self.members} members')
        for key in ('actor', 'critic', 'actor_target', 'critic_target', 'actor_opt',
                    'critic_opt'):
            getattr(self, key).load_state_dict(_merge_states([s[key] for s in states]))
        if self.intrinsic is not None:
            self.intrinsic.load_state_dict(_merge_states([s['intrinsic'] for s in states]))
            self.intrinsic.optimizer.load_state_dict(
                _merge_states([s['intrinsic_opt'] for s in states]))
            if self.intrinsic.low is not None:
                for copy in self.intrinsic.low.values():
                    copy.refresh()
        for k, s in enumerate(states):
            self.set_beta(s['beta'], k)
        self.updates = int(states[0]['updates'])
        if self.low is not None:
            for copy in self.low.values():
                copy.refresh()
        self.after_actor_step()

    def memory_bytes(self):
        """Parameters, targets and Adam moments of the whole population, in bytes."""
        params = sum(p.numel() for m in self._modules() for p in m.parameters())
        if self.intrinsic is not None:
            params += sum(p.numel() for p in self.intrinsic.parameters())
        return int(params * 4 * 3)


def network_bytes_estimate(obs_dim, act_dim, cfg, members):
    """Roughly what a population's networks take (parameters, targets, gradients and two Adam
    moments, fp32), before building it: small next to the replay buffers."""
    def mlp(i, hidden, o):
        dims = [i, *hidden, o]
        return sum(a * b + b for a, b in zip(dims[:-1], dims[1:]))
    spec, td3, ic = spec_of(cfg.algorithm), cfg.td3, cfg.intrinsic
    per = len(spec.agents) * (mlp(obs_dim, td3.hidden, act_dim)
                              + 2 * mlp(obs_dim + act_dim, td3.hidden, 1))
    if spec.uses_intrinsic:
        slots = ic.ensemble_size if ic.model == 'disagreement' else 3
        per += slots * mlp(obs_dim + act_dim, ic.hidden, obs_dim)
    return int(per) * members * 4 * 5
