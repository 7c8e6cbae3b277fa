"""Frozen, documented configuration of every core component (for the CLI, YAML and nodes)."""
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Tuple

ALGORITHMS = ('dexr', 'td3', 'exp', 'derl', 'eipo')
ON_POLICY = ('eipo',)                      # PPO-based: core/eipo.py, not the TD3 family
OFF_POLICY = ('dexr', 'td3', 'exp', 'derl')  # the TD3 family (the ROS graph trains these)
INTRINSIC_MODELS = ('disagreement', 'icm', 'dynamics')
# What Disagreement's and Dynamics' forward models predict: the next state (the official
# Disagreement code and URLB's; Stadie et al.'s Dynamics) or the state change s' - s (what
# this project predicted before 2026-12-22: blind to novel positions, see docs/results.md).
INTRINSIC_TARGETS = ('next_obs', 'delta')
# Matmul precisions of the TD3 family's fast and compiled learners (bf16 matmuls, fp32 masters).
PRECISIONS = ('fp32', 'bf16')
# Learners of the TD3 family: stacked networks, the same with its update compiled by
# torch.compile with its backward passes (needs a C++ compiler), or the plain reference they
# are checked against.
IMPLS = ('fast', 'compiled', 'reference')
EIPO_SWITCH_RULES = ('raw', 'normalised')   # EipoConfig.switch_rule
# The TD3 actor's update (ActorLossConfig, issue 46): the Q term as the paper's TD3 has it, or
# divided by its detached batch mean |Q|; tanh's own gradient at the bounds, or inverting
# gradients; the actors a remedy applies to.
ACTOR_Q_TERMS = ('plain', 'normalised')
ACTOR_BOUNDS = ('tanh', 'inverting')
ACTOR_REMEDY_AGENTS = ('all', 'int')
ACTOR_TRUNKS = ('plain', 'layernorm')


# A.5: (initial, final) truncation probability of each task.
PAPER_TRUNCATION = {
    'PointMaze': (0.01, 0.01),
    'Hopper': (0.01, 0.001), 'Walker2d': (0.01, 0.001), 'HalfCheetah': (0.01, 0.001),
    'Ant': (0.001, 0.001), 'Humanoid': (0.001, 0.001),
    'SparseHopper': (0.01, 0.01), 'SparseWalker2d': (0.01, 0.01),
    'SparseHalfCheetah': (0.01, 0.001), 'SparseAnt': (0.01, 0.01),
    'SparseHumanoid': (0.01, 0.01),
}
EPISODE_HORIZON = 1000
# A.1: the original TD3 hyperparameters; the TD3 paper (Fujimoto et al. 2018, Sec. 6.1) starts
# with 10k uniformly random steps on HalfCheetah and Ant and 1k on the other tasks.
PAPER_START_STEPS = {'HalfCheetah': 10_000, 'Ant': 10_000}
DEFAULT_START_STEPS = 1_000


def is_maze(task_id):
    """A PointMaze task (sparse unit reward, success rate, goal hidden): the one place that
    tells the families apart by name."""
    return str(task_id).startswith('PointMaze')


def _task_key(task_id):
    return 'PointMaze' if is_maze(task_id) else task_id


def paper_start_steps(task_id):
    """Random-action warm-up of a task (A.1: TD3's own values)."""
    body = _task_key(task_id)
    body = body[len('Sparse'):] if body.startswith('Sparse') else body
    return PAPER_START_STEPS.get(body, DEFAULT_START_STEPS)


def paper_truncation(task_id, steps, start_steps=0, horizon=None):
    """A.5's truncation schedule of a task over a run of `steps` env steps, as a
    TruncationConfig: where p_final < p_initial, p falls from the end of the random warm-up
    (`start_steps`) to the end of the budget, whatever the episodes' lengths
    (TruncationSchedule says how)."""
    if ':' in task_id:
        # A task of the user's (gym:<EnvId>, module:callable): A.1's rule, 1 - gamma
        # decaying toward 1/H (H = 1000 unless told).
        p0, p1 = 0.01, min(0.01, 1.0 / (horizon or EPISODE_HORIZON))
    else:
        try:
            p0, p1 = PAPER_TRUNCATION[_task_key(task_id)]
        except KeyError:
            raise ValueError(f'no A.5 truncation schedule for task {task_id!r}')
    if p1 >= p0:
        return TruncationConfig(p0, p1)
    start = min(int(start_steps), int(steps))
    return TruncationConfig(p0, p1, start, int(steps) - start)


def validated_beta(beta):
    """beta as a float, or ValueError: it scales the intrinsic reward (Eq. 7), finite and >= 0."""
    beta = float(beta)
    if not (beta >= 0.0 and beta < float('inf')):
        raise ValueError(f'beta must be a finite number >= 0, got {beta}')
    return beta


@dataclass(frozen=True)
class TD3Config:
    """TD3 as in Fujimoto et al. 2018, the official hyperparameters (paper A.1, A.4.1)."""

    hidden: Tuple[int, ...] = (256, 256)   # actor and critic MLP widths, ReLU (A.4.1)
    lr: float = 3e-4                       # Adam, actor and critic (A.4.1)
    gamma: float = 0.99
    tau: float = 0.005                     # target network polyak factor
    policy_noise: float = 0.2              # target policy smoothing, x max_action
    noise_clip: float = 0.5                # x max_action
    policy_delay: int = 2                  # actor and targets updated every 2 critic updates
    batch_size: int = 256
    expl_noise: float = 0.1                # Gaussian collection noise, x max_action


@dataclass(frozen=True)
class IntrinsicConfig:
    """Intrinsic reward model b(s, a, s'), trained every env step (A.1)."""

    model: str = 'disagreement'            # one of INTRINSIC_MODELS
    hidden: Tuple[int, ...] = (256, 256)
    lr: float = 1e-4                       # Adam (A.4.1)
    batch_fraction: float = 0.25           # share of each sampled batch it trains on (A.1)
    ensemble_size: int = 5                 # Disagreement (Pathak et al. 2019)
    feature_dim: int = 64                  # ICM feature size (Pathak et al. 2017)
    icm_forward_weight: float = 0.2        # ICM: (1 - w) * inverse + w * forward loss
    # Disagreement and Dynamics predict s' (pathak22/exploration-by-disagreement dynamics.py:
    # next features; rll-research/url_benchmark agent/disagreement.py: next_obs), or 'delta'.
    target: str = 'next_obs'

    def validate(self):
        if self.model not in INTRINSIC_MODELS:
            raise ValueError(f'unknown intrinsic model {self.model!r}; '
                             f'choose from {INTRINSIC_MODELS}')
        if self.target not in INTRINSIC_TARGETS:
            raise ValueError(f'unknown intrinsic target {self.target!r}; '
                             f'choose from {INTRINSIC_TARGETS}')
        return self


@dataclass(frozen=True)
class ActorLossConfig:
    """Remedies for a deterministic tanh actor that saturates under a large bonus (issue 46,
    docs/maze-diagnosis.md); the defaults are TD3's own update, the paper's (A.1), bit for bit."""

    # lambda x batch mean of sum_j u_j^2 over the pre-tanh outputs u (rlkit's TD3/DDPG
    # policy_pre_activation_weight): pulls a saturated unit back where tanh's slope cannot.
    preact_penalty: float = 0.0
    # 'normalised': -Q / mean|Q| (detached), TD3+BC's lambda (Fujimoto & Gu 2021) without BC:
    # the actor's step no longer depends on the reward's scale, so one penalty fits any beta.
    q_term: str = 'plain'
    # 'inverting': Hausknecht & Stone 2016's inverting gradients at the action bounds, in
    # tanh's place on the backward pass (tanh's slope at a bound would zero them too).
    bounds: str = 'tanh'
    agents: str = 'all'                    # 'int': the remedy on the int actor only
    # 'layernorm': LayerNorm after the actor's first hidden layer, before its ReLU (URLB's
    # DDPG actor trunk, rll-research/url_benchmark), without a learnable gain and bias: no
    # parameters of its own (the stacked learners' state is unchanged; the reference actor's
    # nn.Sequential keys shift past it, so a policy node without the trunk refuses the
    # weights by their names rather than acting with another network).
    trunk: str = 'plain'

    @property
    def active(self):
        return (self.preact_penalty > 0.0 or self.q_term != 'plain' or self.bounds != 'tanh'
                or self.trunk != 'plain')

    def applies_to(self, agent):
        """Whether the remedies are the named actor's ('ext', 'int', 'td3', ...): the one rule
        every learner (reference, fast, stacked) and the policy node follow."""
        return self.agents in ('all', agent)

    def layer_norm_on(self, agent):
        """Whether the named actor has the LayerNorm trunk."""
        return self.trunk == 'layernorm' and self.applies_to(agent)

    @property
    def label(self):
        """Short name of the remedies ('' for TD3's own update): qnorm-pen0.1-invgrad-on-int."""
        if not self.active:
            return ''
        parts = (['qnorm'] if self.q_term == 'normalised' else []) + \
            ([f'pen{self.preact_penalty:g}'] if self.preact_penalty > 0 else []) + \
            (['invgrad'] if self.bounds == 'inverting' else []) + \
            (['ln'] if self.trunk == 'layernorm' else []) + \
            ([f'on-{self.agents}'] if self.agents != 'all' else [])
        return '-'.join(parts)

    def validate(self, algorithm=None):
        penalty = float(self.preact_penalty)
        if not (0.0 <= penalty < float('inf')):
            raise ValueError(f'actor preact_penalty must be a finite number >= 0, got {penalty}')
        for name, allowed in (('q_term', ACTOR_Q_TERMS), ('bounds', ACTOR_BOUNDS),
                              ('trunk', ACTOR_TRUNKS), ('agents', ACTOR_REMEDY_AGENTS)):
            if getattr(self, name) not in allowed:
                raise ValueError(f'unknown actor {name} {getattr(self, name)!r}; choose from '
                                 f'{allowed}')
        if self.active and algorithm in ON_POLICY:
            raise ValueError(f'{algorithm} is PPO-based and keeps its own update: the TD3 actor '
                             'remedies do not apply to it')
        if self.active and self.agents == 'int' and algorithm == 'td3':
            raise ValueError('td3 has no int actor: a remedy on the int actor only would change '
                             'nothing (use agents all)')
        return self


@dataclass(frozen=True)
class TruncationConfig:
    """DEXR's switch from ext to int (Algorithm 1 lines 4-9; A.1, A.5)."""

    truncation_p: float = 0.01             # initial p: 1 - gamma (A.1)
    truncation_p_final: float = 0.01       # floor: 1/H or the A.5 value of the task
    # p falls geometrically over the run's env steps [start, start + steps] (A.1, A.5), e.g.
    # from the end of the random warm-up to the end of the budget; 0 steps: p stays constant.
    truncation_decay_start: int = 0
    truncation_decay_steps: int = 0

    def validate(self):
        if not 0.0 <= self.truncation_p <= 1.0:
            raise ValueError(f'truncation_p must be in [0, 1], got {self.truncation_p}')
        if not 0.0 <= self.truncation_p_final <= 1.0:
            raise ValueError('truncation_p_final must be in [0, 1], '
                             f'got {self.truncation_p_final}')
        for name in ('truncation_decay_start', 'truncation_decay_steps'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f'{name} must be a whole number of env steps >= 0, got '
                                 f'{value!r}')
        return self


TRUNCATION_FIELDS = ('truncation_p', 'truncation_p_final', 'truncation_decay_start',
                     'truncation_decay_steps')


@dataclass(frozen=True)
class EipoConfig:
    """EIPO on PPO for continuous actions (Chen et al. 2022; paper A.1, A.4.2)."""

    hidden: Tuple[int, ...] = (64, 64)     # value and actor MLPs, ReLU (A.4.2)
    lr: float = 3e-4                       # Adam, policies and values (A.4.2)
    num_envs: int = 32                     # A.4.2
    num_steps: int = 32                    # rollout length per env (A.4.2)
    minibatch: int = 64                    # A.4.2 "batch size"
    epochs: int = 10                       # A.4.2
    gamma: float = 0.99
    gae_lambda: float = 0.95               # EIPO's and PPO's default
    clip: float = 0.2                      # PPO's MuJoCo ratio clip
    value_coef: float = 0.5
    entropy_coef: float = 0.0              # PPO's MuJoCo setting
    max_grad_norm: float = 0.5
    alpha: float = 0.5                     # initial multiplier (official run: 0.5)
    alpha_lr: float = 0.005                # official run
    alpha_grad_clip: float = 0.05          # official run: -alpha_clip=g-0.05,0.05
    # The stage switch compares this update's objective mean with the last one's: 'raw' the
    # means of U+ / U- (what the rule is about), 'normalised' the means after normalising them,
    # as the official code does (0 up to rounding: the switch is then near a coin flip).
    switch_rule: str = 'raw'

    def validate(self):
        for name in ('num_envs', 'num_steps', 'minibatch', 'epochs'):
            if getattr(self, name) < 1:
                raise ValueError(f'eipo.{name} must be >= 1, got {getattr(self, name)}')
        if not 0.0 < self.clip < 1.0:
            raise ValueError(f'eipo.clip must be in (0, 1), got {self.clip}')
        if self.switch_rule not in EIPO_SWITCH_RULES:
            raise ValueError(f'eipo.switch_rule must be one of {EIPO_SWITCH_RULES}, got '
                             f'{self.switch_rule!r}')
        return self


@dataclass(frozen=True)
class AgentConfig:
    """Which algorithm, with which intrinsic model and scale, on which networks."""

    algorithm: str = 'dexr'                # one of ALGORITHMS
    beta: float = 1.0                      # intrinsic reward scale (Eq. 7)
    # int learns from int_reward_scale x (r + beta b): a positive constant leaves Eq. 7's
    # objective (its argmax) as it is and divides int's Q, and with it the action gradients
    # its actor follows (docs/maze-diagnosis.md). 1 is the paper's.
    int_reward_scale: float = 1.0
    impl: str = 'fast'                     # one of IMPLS
    td3: TD3Config = field(default_factory=TD3Config)
    actor: ActorLossConfig = field(default_factory=ActorLossConfig)
    intrinsic: IntrinsicConfig = field(default_factory=IntrinsicConfig)
    eipo: EipoConfig = field(default_factory=EipoConfig)

    def validate(self):
        if self.algorithm not in ALGORITHMS:
            raise ValueError(f'unknown algorithm {self.algorithm!r}; choose from {ALGORITHMS}')
        self.intrinsic.validate()
        self.actor.validate(self.algorithm)
        if self.impl not in IMPLS:
            raise ValueError(f'unknown learner impl {self.impl!r}; choose from {IMPLS}')
        validated_beta(self.beta)
        scale = float(self.int_reward_scale)
        if not (0.0 < scale < float('inf')):
            raise ValueError(f'int_reward_scale must be a finite number > 0, got {scale}')
        self.eipo.validate()
        return self


@dataclass(frozen=True)
class RunConfig:
    """One training run of the in-process runner (and of the ROS graph)."""

    task: str = 'PointMaze-MediumUMaze'
    steps: int = 100_000
    seed: int = 0
    start_steps: int = 5_000               # uniformly random actions first (official TD3: 25k)
    eval_every: int = 5_000
    eval_episodes: int = 5
    log_every: int = 1_000
    threads: int = 0                       # torch intra-op threads; 0 leaves torch's default
    agent: AgentConfig = field(default_factory=AgentConfig)
    truncation: TruncationConfig = field(default_factory=TruncationConfig)

    def validate(self):
        for name in ('steps', 'start_steps', 'eval_every', 'eval_episodes', 'log_every'):
            if getattr(self, name) < 0:
                raise ValueError(f'{name} must be >= 0, got {getattr(self, name)}')
        self.agent.validate()
        self.truncation.validate()
        return self


def to_dict(cfg):
    """Nested plain dict (tuples as lists), for YAML and the run directory."""
    def plain(v):
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, (tuple, list)):
            return [plain(x) for x in v]
        return v
    return plain(asdict(cfg))


def _upgrade_truncation(data):
    """A run recorded before p followed the step count kept a per-episode `truncation_decay`.
    It meant "decay over the budget" (but reached the floor early where episodes were short):
    read it as that intent, over the run's steps after its warm-up; 1.0 meant constant."""
    trunc = dict(data.get('truncation') or {})
    if 'truncation_decay' not in trunc:
        return data
    decay = float(trunc.pop('truncation_decay'))
    if decay < 1.0:
        steps = int(data.get('steps', RunConfig.steps))
        start = min(steps, int(data.get('start_steps', RunConfig.start_steps)))
        trunc.update(truncation_decay_start=start, truncation_decay_steps=steps - start)
    return dict(data, truncation=trunc)


def _upgrade_intrinsic_target(data):
    """A run recorded before IntrinsicConfig.target existed predicted s' - s: read it so, so
    that resuming it goes on as it started. A record holds every other field (to_dict writes
    them all); a user's partial file gets the default."""
    agent = data.get('agent')
    if not isinstance(agent, dict) or not isinstance(agent.get('intrinsic'), dict):
        return data
    others = {f.name for f in fields(IntrinsicConfig)} - {'target'}
    if 'target' in agent['intrinsic'] or not others <= set(agent['intrinsic']):
        return data
    intrinsic = dict(agent['intrinsic'], target='delta')
    return dict(data, agent=dict(agent, intrinsic=intrinsic))


def from_dict(cls, data):
    """Build `cls` from a nested dict, refusing unknown keys with their names."""
    data = dict(data or {})
    if cls is RunConfig:
        data = _upgrade_intrinsic_target(_upgrade_truncation(data))
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise ValueError(f'unknown {cls.__name__} keys: {", ".join(unknown)}')
    kwargs = {}
    for name, value in data.items():
        default = getattr(cls(), name)
        if hasattr(default, '__dataclass_fields__'):
            kwargs[name] = from_dict(type(default), value)
        elif isinstance(default, tuple):
            kwargs[name] = tuple(value)
        elif isinstance(default, float) and isinstance(value, (int, float, str)):
            kwargs[name] = float(value)    # YAML turns 1e-3 into a string and 10000 into an int
        else:
            kwargs[name] = value
    return cls(**kwargs)


__all__ = ['is_maze', 'validated_beta', 'paper_truncation', 'paper_start_steps',
           'PAPER_TRUNCATION', 'TRUNCATION_FIELDS', 'ALGORITHMS', 'INTRINSIC_MODELS', 'IMPLS',
           'PRECISIONS', 'EIPO_SWITCH_RULES', 'ACTOR_Q_TERMS', 'ACTOR_BOUNDS',
           'ACTOR_REMEDY_AGENTS', 'ACTOR_TRUNKS', 'ActorLossConfig', 'INTRINSIC_TARGETS', 'ON_POLICY', 'OFF_POLICY', 'TD3Config',
           'IntrinsicConfig', 'TruncationConfig', 'EipoConfig', 'AgentConfig', 'RunConfig',
           'to_dict', 'from_dict', 'replace']
