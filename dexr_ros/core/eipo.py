"""EIPO (Chen et al. 2022, "Redeeming intrinsic rewards via constrained optimization") on PPO
for continuous actions: the paper's fourth baseline (A.1, A.4.2).

Two Gaussian policies: pi_E+I ('mixed', trained toward extrinsic + intrinsic return) and pi_E
('ext', extrinsic only, the one evaluated); three values: V_E and V_I of the mixed policy and
V_E of the ext policy. Rollouts alternate between a max stage (pi_E collects; the mixed policy
ascends U+ = r_E + r_I + alpha * A_E^{pi_E}, pi_E ascends A_E^{pi_E}) and a min stage (pi_E+I
collects; pi_E ascends U- = (alpha - 1) r_E - r_I + A_{E+I}^{pi_E+I}, the mixed policy ascends
A_{E+I}). The multiplier alpha moves by the clipped surrogate of the mixed policy on pi_E's
extrinsic advantage, in the max stage's last epoch. Written from the paper and the official
code (Improbable-AI/eipo, rlpyt/algos/pg/ppo.py and base.py), whose signs and update order it
follows; see docs/eipo.md for the choices where the continuous version had to decide.
"""
from typing import NamedTuple

import numpy as np
import torch
from gymnasium.wrappers.utils import RunningMeanStd as _GymRunningMeanStd
from torch import nn

from .config import validated_beta
from .intrinsic import make_intrinsic
from .networks import mlp


def seeded_generator(seed):
    """EIPO's streams for a run's seed (the runner and the learner node alike): the networks'
    init through torch's global generator, and the returned generator for the rollouts'
    minibatch order and the learner's sampling."""
    init, acting = np.random.SeedSequence(seed).spawn(2)
    torch.manual_seed(int(init.generate_state(1)[0]))
    return torch.Generator().manual_seed(int(acting.generate_state(1)[0]))


def gae(rewards, values, dones, last_value, gamma, lam):
    """Generalised advantage estimation over a [T, N] rollout. dones[t] = 1 if the episode
    ended after step t (no bootstrap across it); last_value [N] is V(s_T).
    Returns (advantages, returns), each [T, N]."""
    adv = torch.zeros_like(rewards)
    running = torch.zeros_like(last_value)
    for t in reversed(range(rewards.shape[0])):
        next_value = last_value if t == rewards.shape[0] - 1 else values[t + 1]
        live = 1.0 - dones[t]
        delta = rewards[t] + gamma * next_value * live - values[t]
        running = delta + gamma * lam * live * running
        adv[t] = running
    return adv, adv + values


def clipped_surrogate_loss(logp_new, logp_old, advantage, clip):
    """PPO's clipped objective, negated: -E[min(r A, clip(r, 1 - eps, 1 + eps) A)]."""
    ratio = torch.exp(logp_new - logp_old)
    return -torch.min(ratio * advantage, ratio.clamp(1.0 - clip, 1.0 + clip) * advantage).mean()


def _normalised(x):
    return (x - x.mean()) / max(float(x.std()), 1e-6)


def alpha_step(alpha, alpha_loss, lr, grad_clip):
    """The multiplier's update of the official code: alpha <- alpha - lr * clip(L_alpha), with
    L_alpha the clipped surrogate loss of the mixed policy on pi_E's extrinsic advantage:
    alpha grows while the mixed policy does better on the extrinsic return than pi_E."""
    return float(alpha - lr * np.clip(alpha_loss, -grad_clip, grad_clip))


def to_bounds(action, high):
    """The action the env receives: the Gaussian sample truncated to the bounds, as PPO's
    continuous version does (the log-probability stays that of the sample)."""
    return np.clip(action, -high, high).astype(np.float32)


class GaussianPolicy(nn.Module):
    """Diagonal Gaussian with a state-independent log std (PPO's MuJoCo policy)."""

    def __init__(self, obs_dim, act_dim, hidden):
        super().__init__()
        self.mean = mlp(obs_dim, hidden, act_dim)
        self.log_std = nn.Parameter(torch.zeros(act_dim))

    def dist(self, obs):
        return torch.distributions.Normal(self.mean(obs), self.log_std.exp())

    def log_prob(self, obs, action):
        return self.dist(obs).log_prob(action).sum(-1)


class RunningMeanStd(_GymRunningMeanStd):
    """gymnasium's running mean and variance, with a state a weights_only checkpoint loads."""

    def update(self, x):
        super().update(np.asarray(x, np.float64).reshape(-1, *self.mean.shape))

    def state_dict(self):
        return {'mean': torch.as_tensor(self.mean), 'var': torch.as_tensor(self.var),
                'count': float(self.count)}

    def load_state_dict(self, s):
        self.mean, self.var = s['mean'].numpy(), s['var'].numpy()
        self.count = float(s['count'])


class ReturnNormalizer:
    """Rewards divided by the running std of their discounted return (Burda et al. 2018, as
    EIPO normalises both rewards)."""

    def __init__(self, num_envs, gamma):
        self.rms, self.gamma = RunningMeanStd(), gamma
        self.ret = np.zeros(num_envs)

    def __call__(self, rewards, dones):
        r, d = np.asarray(rewards, np.float64), np.asarray(dones, np.float64)
        for t in range(r.shape[0]):
            self.ret = self.ret * self.gamma + r[t]
            self.rms.update(self.ret)
            self.ret = self.ret * (1.0 - d[t])
        return torch.as_tensor(r / np.sqrt(self.rms.var + 1e-8), dtype=torch.float32)


class EipoActor(nn.Module):
    """What an EIPO actor acts with, and all the weights topic carries for EIPO: both policies,
    the observation normaliser and which policy collects now (the stage), so an actor in
    another process samples exactly as EipoLearner.act would."""

    def __init__(self, obs_dim, act_dim, hidden):
        super().__init__()
        self.policies = nn.ModuleDict({'mixed': GaussianPolicy(obs_dim, act_dim, hidden),
                                       'ext': GaussianPolicy(obs_dim, act_dim, hidden)})
        self.register_buffer('obs_mean', torch.zeros(obs_dim))
        self.register_buffer('obs_var', torch.ones(obs_dim))
        self.register_buffer('mixed_acts', torch.zeros(1))

    @torch.no_grad()
    def load_from(self, learner):
        self.policies.load_state_dict(learner.policies.state_dict())
        self.obs_mean.copy_(torch.as_tensor(learner.obs_rms.mean))
        self.obs_var.copy_(torch.as_tensor(learner.obs_rms.var))
        self.mixed_acts.fill_(float(learner.acting == 'mixed'))
        return self

    @property
    def acting(self):
        return 'mixed' if float(self.mixed_acts) > 0.5 else 'ext'

    @torch.no_grad()
    def sample(self, obs, generator=None):
        """One observation [o] -> the collecting policy's Gaussian sample [a] (numpy)."""
        x = (torch.as_tensor(np.asarray(obs), dtype=torch.float32) - self.obs_mean) \
            / torch.sqrt(self.obs_var + 1e-8)
        dist = self.policies[self.acting].dist(x.clamp(-10.0, 10.0))
        noise = torch.randn(dist.mean.shape, generator=generator)
        return (dist.mean + dist.stddev * noise).numpy()


class OnPolicyActing:
    """An EIPO actor's half of the on-policy rule: it acts only with weights from the learner,
    and at most rollout_steps times per weights version (its share of the learner's rollout);
    the learner publishes the next version after its update."""

    def __init__(self, actor, rollout_steps, seed):
        self.actor, self.rollout_steps = actor, int(rollout_steps)
        self.generator = torch.Generator().manual_seed(int(seed))
        self.acted = 0            # actions with the current version
        self.steps = 0            # actions in all

    def ready(self, version):
        return version > 0 and self.acted < self.rollout_steps

    def new_version(self):
        self.acted = 0

    def step(self, obs):
        self.acted += 1
        self.steps += 1
        return self.actor.sample(obs, self.generator)


class Rollout(NamedTuple):
    obs: torch.Tensor          # [T, N, o] normalised as the policies saw them
    raw_obs: torch.Tensor      # [T, N, o] as the env gave them (for the intrinsic model)
    action: torch.Tensor       # [T, N, a] the Gaussian samples
    env_action: torch.Tensor   # [T, N, a] what the envs received (truncated to the bounds)
    logp: torch.Tensor         # [T, N] log-probability under the collecting policy
    reward: torch.Tensor       # [T, N] task reward
    done: torch.Tensor         # [T, N] 1 if the episode ended after the step
    next_raw_obs: torch.Tensor  # [T, N, o] the true next observations
    last_obs: torch.Tensor     # [N, o] normalised s_T, for the bootstrap


class EipoLearner:
    VALUES = ('ext_mixed', 'int_mixed', 'ext')    # V_E^{pi_E+I}, V_I^{pi_E+I}, V_E^{pi_E}

    def __init__(self, obs_dim, act_dim, cfg, generator=None, use_intrinsic=True):
        """cfg: AgentConfig (cfg.eipo, cfg.intrinsic, cfg.beta). use_intrinsic=False trains
        plain PPO (the ext policy only), for the learning check."""
        self.cfg, e = cfg, cfg.eipo
        self.e = e
        self.policies = nn.ModuleDict({'mixed': GaussianPolicy(obs_dim, act_dim, e.hidden),
                                       'ext': GaussianPolicy(obs_dim, act_dim, e.hidden)})
        self.values = nn.ModuleDict({k: mlp(obs_dim, e.hidden, 1) for k in self.VALUES})
        self.params = [*self.policies.parameters(), *self.values.parameters()]
        self.opt = torch.optim.Adam(self.params, lr=e.lr, eps=1e-5)
        self.use_intrinsic = use_intrinsic
        self.intrinsic = (make_intrinsic(obs_dim, act_dim, cfg.intrinsic) if use_intrinsic
                          else None)
        self.beta = float(cfg.beta)
        self.obs_rms = RunningMeanStd(shape=(obs_dim,))
        self.ext_norm = ReturnNormalizer(e.num_envs, e.gamma)
        self.int_norm = ReturnNormalizer(e.num_envs, e.gamma)
        self.alpha = float(e.alpha)
        self.max_stage = False            # the official code starts in the min stage
        self.last_u = {'plus': 0.0, 'minus': 0.0}
        self.generator = generator
        self.updates = 0

    def set_beta(self, beta):
        self.beta = validated_beta(beta)

    @property
    def acting(self):
        """Which policy collects the next rollout: pi_E in the max stage, else pi_E+I."""
        if not self.use_intrinsic:
            return 'ext'
        return 'ext' if self.max_stage else 'mixed'

    def normalise(self, obs):
        x = (np.asarray(obs, np.float64) - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + 1e-8)
        return torch.as_tensor(np.clip(x, -10.0, 10.0), dtype=torch.float32)

    @torch.no_grad()
    def act(self, obs):
        """(normalised obs, sampled actions [N, a], their log-probs [N]) of the collecting
        policy."""
        x = self.normalise(obs)
        dist = self.policies[self.acting].dist(x)
        action = dist.mean + dist.stddev * torch.randn(dist.mean.shape, generator=self.generator)
        return x, action, dist.log_prob(action).sum(-1)

    @torch.no_grad()
    def mean_action(self, obs):
        """The deterministic action of pi_E (evaluation), before truncation."""
        return self.policies['ext'].mean(self.normalise(obs)).numpy()

    @torch.no_grad()
    def value(self, obs):
        return self.values['ext'](self.normalise(obs)).squeeze(-1).numpy()

    def _advantages(self, ro):
        e, T, N = self.e, *ro.reward.shape
        with torch.no_grad():
            v = {k: self.values[k](ro.obs).squeeze(-1) for k in self.VALUES}
            bv = {k: self.values[k](ro.last_obs).squeeze(-1) for k in self.VALUES}
            r_e = self.ext_norm(ro.reward.numpy(), ro.done.numpy())
            if self.use_intrinsic:
                o = ro.raw_obs.shape[-1]
                bonus = self.intrinsic.reward(ro.raw_obs.reshape(-1, o),
                                              ro.env_action.reshape(T * N, -1),
                                              ro.next_raw_obs.reshape(-1, o)).view(T, N)
                r_i = self.beta * self.int_norm(bonus.numpy(), ro.done.numpy())
            else:
                bonus = r_i = torch.zeros_like(r_e)
            adv_ext, ret_ext = gae(r_e, v['ext'], ro.done, bv['ext'], e.gamma, e.gae_lambda)
            adv_em, ret_em = gae(r_e, v['ext_mixed'], ro.done, bv['ext_mixed'], e.gamma,
                                 e.gae_lambda)
            adv_im, ret_im = gae(r_i, v['int_mixed'], ro.done, bv['int_mixed'], e.gamma,
                                 e.gae_lambda)
        return {'r_e': r_e, 'r_i': r_i, 'bonus': bonus, 'adv_ext': adv_ext,
                'ret_ext': ret_ext, 'adv_mixed': adv_em + adv_im, 'ret_em': ret_em,
                'ret_im': ret_im}

    def update(self, ro):
        """One EIPO (or PPO) update on a rollout; returns float metrics."""
        e, T, N = self.e, *ro.reward.shape
        a = self._advantages(ro)
        # base.py: U+ (max stage) and U- (min stage), both kept for the switching rule.
        u_plus = a['r_e'] + a['r_i'] + self.alpha * a['adv_ext']
        u_minus = (self.alpha - 1.0) * a['r_e'] - a['r_i'] + a['adv_mixed']
        stage_max = self.max_stage and self.use_intrinsic
        if not self.use_intrinsic:
            main = a['adv_ext']
        else:
            main = u_plus if stage_max else u_minus
        main = _normalised(main)

        flat = lambda x: x.reshape(T * N, *x.shape[2:])   # noqa: E731
        obs, act, logp_old = flat(ro.obs), flat(ro.action), flat(ro.logp)
        main, adv_ext, adv_mixed = flat(main), flat(a['adv_ext']), flat(a['adv_mixed'])
        ret_ext, ret_em, ret_im = flat(a['ret_ext']), flat(a['ret_em']), flat(a['ret_im'])
        raw, env_act, nxt = flat(ro.raw_obs), flat(ro.env_action), flat(ro.next_raw_obs)
        metrics, b = {'alpha_loss': 0.0}, T * N
        for epoch in range(e.epochs):
            perm = torch.randperm(b, generator=self.generator)
            for start in range(0, b, e.minibatch):
                i = perm[start:start + e.minibatch]
                lp_ext = self.policies['ext'].log_prob(obs[i], act[i])
                ent = self.policies['ext'].dist(obs[i]).entropy().sum(-1).mean()
                if not self.use_intrinsic:          # plain PPO on pi_E
                    loss = clipped_surrogate_loss(lp_ext, logp_old[i], main[i], e.clip) \
                        + e.value_coef * self._v_loss('ext', obs[i], ret_ext[i])
                elif stage_max:
                    lp_mix = self.policies['mixed'].log_prob(obs[i], act[i])
                    loss = (clipped_surrogate_loss(lp_mix, logp_old[i], main[i], e.clip)
                            + clipped_surrogate_loss(lp_ext, logp_old[i], adv_ext[i], e.clip)
                            + e.value_coef * self._v_loss('ext', obs[i], ret_ext[i]))
                    if epoch == e.epochs - 1:
                        with torch.no_grad():
                            alpha_loss = float(clipped_surrogate_loss(
                                lp_mix, logp_old[i], adv_ext[i], e.clip))
                        self.alpha = alpha_step(self.alpha, alpha_loss, e.alpha_lr,
                                                e.alpha_grad_clip)
                        metrics['alpha_loss'] = alpha_loss
                else:
                    lp_mix = self.policies['mixed'].log_prob(obs[i], act[i])
                    loss = (clipped_surrogate_loss(lp_ext, logp_old[i], main[i], e.clip)
                            + clipped_surrogate_loss(lp_mix, logp_old[i], adv_mixed[i], e.clip)
                            + e.value_coef * (self._v_loss('ext_mixed', obs[i], ret_em[i])
                                              + self._v_loss('int_mixed', obs[i], ret_im[i])))
                loss = loss - e.entropy_coef * ent
                self.opt.zero_grad(set_to_none=True)
                loss.backward()
                nn.utils.clip_grad_norm_(self.params, e.max_grad_norm)
                self.opt.step()
                if self.use_intrinsic:   # its own Adam (A.4.2: lr 1e-4)
                    metrics.update({k: float(v) for k, v in
                                    self.intrinsic.update(raw[i], env_act[i], nxt[i]).items()})
        metrics.update({'loss': float(loss.detach()), 'alpha': self.alpha,
                        'max_stage': int(stage_max), 'u_plus': float(u_plus.mean()),
                        'u_minus': float(u_minus.mean()),
                        'intrinsic_reward': float(a['bonus'].mean()),
                        'ext_log_std': float(self.policies['ext'].log_std.detach().mean())})
        if e.switch_rule == 'normalised':
            u_plus, u_minus = _normalised(u_plus), _normalised(u_minus)
        self._switch(float(u_plus.mean()), float(u_minus.mean()))
        self.obs_rms.update(ro.raw_obs.reshape(-1, ro.raw_obs.shape[-1]).numpy())
        self.updates += 1
        return metrics

    def _v_loss(self, name, obs, ret):
        return 0.5 * (self.values[name](obs).squeeze(-1) - ret).pow(2).mean()

    def _switch(self, u_plus, u_minus):
        """The official 'diff' rule: leave a stage once its objective stopped improving.
        (The official code compares the means after normalising the advantage, which are 0
        up to rounding: switch_rule 'normalised'; by default we compare the raw means, which
        is what the rule is about.)"""
        if self.max_stage and u_plus - self.last_u['plus'] <= 0:
            self.max_stage = False
        elif not self.max_stage and u_minus - self.last_u['minus'] <= 0:
            self.max_stage = True
        self.last_u = {'plus': u_plus, 'minus': u_minus}

    def state_dict(self):
        state = {'impl': 'eipo', 'policies': self.policies.state_dict(),
                 'values': self.values.state_dict(), 'opt': self.opt.state_dict(),
                 'alpha': self.alpha, 'max_stage': self.max_stage, 'last_u': self.last_u,
                 'obs_rms': self.obs_rms.state_dict(), 'updates': self.updates,
                 'beta': self.beta}
        state['return_norms'] = {k: {**n.rms.state_dict(), 'ret': torch.as_tensor(n.ret)}
                                 for k, n in (('ext', self.ext_norm), ('int', self.int_norm))}
        if self.intrinsic is not None:
            state['intrinsic'] = self.intrinsic.state_dict()
            state['intrinsic_opt'] = self.intrinsic.optimizer.state_dict()
        return state

    def load_state_dict(self, state):
        """Continue from state_dict() (a restarted learner node)."""
        self.policies.load_state_dict(state['policies'])
        self.values.load_state_dict(state['values'])
        self.opt.load_state_dict(state['opt'])
        self.alpha, self.max_stage = float(state['alpha']), bool(state['max_stage'])
        self.last_u = dict(state['last_u'])
        self.obs_rms.load_state_dict(state['obs_rms'])
        self.updates, self.beta = int(state['updates']), float(state['beta'])
        for k, n in (('ext', self.ext_norm), ('int', self.int_norm)):
            if k in state.get('return_norms', {}):
                n.rms.load_state_dict(state['return_norms'][k])
                n.ret = state['return_norms'][k]['ret'].numpy().copy()
        if self.intrinsic is not None and 'intrinsic' in state:
            self.intrinsic.load_state_dict(state['intrinsic'])
            self.intrinsic.optimizer.load_state_dict(state['intrinsic_opt'])
