"""A run's options, defined once: every RunConfig field with its help, its flag (of `train` and
of `bringup`) and its parameter on the graph's nodes, so that the commands and the nodes
cannot disagree about what a run can be given (issue 40). No argparse and no ROS here: the
commands and the nodes build their flags and parameter descriptors from this table.

Where a field does not apply to the ROS graph, `graph` holds the reason (the bringup has no
flag for it and the nodes no parameter); everything else is a flag of both commands.
"""
from dataclasses import dataclass, fields, is_dataclass, replace

from .config import (ACTOR_BOUNDS, ACTOR_Q_TERMS, ACTOR_REMEDY_AGENTS, ACTOR_TRUNKS,
                     ALGORITHMS, EIPO_SWITCH_RULES, IMPLS, INTRINSIC_MODELS, INTRINSIC_TARGETS,
                     RunConfig)


@dataclass(frozen=True)
class Option:
    path: str                    # the RunConfig field, dotted: 'agent.td3.hidden'
    help: str
    name: str = ''               # flag --<name with dashes> and node parameter <name>
    node: str = 'learner'        # the graph node whose parameter it is
    choices: tuple = ()
    low: float = None            # smallest value a node's descriptor accepts
    high: float = None
    runtime: bool = False        # `ros2 param set` changes it while the run trains
    graph: str = ''              # non-empty: why the graph has no such option

    @property
    def param(self):
        return self.name or self.path.rsplit('.', 1)[-1]

    @property
    def flag(self):
        return '--' + self.param.replace('_', '-')

    @property
    def dest(self):
        return self.param

    def default(self, cfg=None):
        return get_path(cfg or RunConfig(), self.path)


_EIPO = 'eipo trains through the graph with its own learner node (the actors are its envs)'

OPTIONS = (
    Option('task', 'task id, e.g. PointMaze-MediumUMaze, Hopper, SparseHopper; gym:<EnvId> (a '
           'gymnasium env with Box spaces) or <module>:<callable> returning one'),
    Option('steps', 'env step budget (all actors together)', low=0),
    Option('seed', 'seed', low=0),
    Option('start_steps', "uniformly random actions first (default: TD3's own, 10k on "
           'HalfCheetah/Ant, 1k elsewhere; all actors together)', low=0),
    Option('eval_every', "evaluate the ext actor every N env steps (0: never)", low=0),
    Option('eval_episodes', 'episodes per evaluation', low=0),
    Option('log_every', 'updates per train.csv row', low=1),
    Option('threads', 'torch threads (0: torch default)', low=0),
    Option('agent.algorithm', 'algorithm', choices=ALGORITHMS),
    Option('agent.beta', 'intrinsic reward scale in the int target r + beta * b (Eq. 7)',
           low=0.0, high=1e12, runtime=True),
    Option('agent.int_reward_scale', "int learns from this x (r + beta b) (1: the paper's): the "
           'same objective, its Q divided (docs/maze-diagnosis.md)', low=1e-12, high=1e12),
    Option('agent.impl', 'learner implementation (fast; compiled: fast with its gradients '
           'compiled by torch.compile, backward passes included, tens of seconds to compile; '
           'reference: the plain one)', choices=IMPLS),
    Option('agent.td3.hidden', 'actor and critic widths, e.g. 256 256 (A.4.1); eipo: its '
           "networks' widths in the graph", name='hidden'),
    Option('agent.td3.lr', 'Adam learning rate of actors and critics (A.4.1)', name='lr',
           low=1e-12, high=1.0),
    Option('agent.td3.gamma', 'discount', name='gamma', low=0.0, high=1.0),
    Option('agent.td3.tau', 'target networks: polyak factor', name='tau', low=0.0, high=1.0),
    Option('agent.td3.policy_noise', 'target policy smoothing noise x max_action',
           name='policy_noise', low=0.0, high=10.0),
    Option('agent.td3.noise_clip', 'clip of the smoothing noise x max_action',
           name='noise_clip', low=0.0, high=10.0),
    Option('agent.td3.policy_delay', 'critic updates per actor and target update',
           name='policy_delay', low=1),
    Option('agent.td3.batch_size', 'replay batch size (A.4.1)', name='batch_size', low=1),
    Option('agent.td3.expl_noise', 'Gaussian collection noise x max_action (TD3)',
           name='expl_noise', node='policy', low=0.0, high=10.0),
    Option('agent.actor.preact_penalty', "actor remedy (issue 46): + lambda x mean_B sum_j "
           "u_j^2 on the actor's pre-tanh outputs (rlkit's policy_pre_activation_weight; 0: "
           "the paper's TD3)", name='actor_preact_penalty', low=0.0, high=1e6),
    Option('agent.actor.q_term', "actor remedy: the actor's Q term as TD3's (plain) or divided "
           "by its detached batch mean |Q| (normalised: TD3+BC's, scale-free)",
           name='actor_q_term', choices=ACTOR_Q_TERMS),
    Option('agent.actor.bounds', "actor remedy: tanh's own gradient at the action bounds "
           "(tanh) or inverting gradients there (Hausknecht & Stone 2016)",
           name='actor_bounds', choices=ACTOR_BOUNDS),
    Option('agent.actor.trunk', "actor remedy: TD3's MLP (plain) or a LayerNorm without gain "
           "and bias after its first hidden layer (layernorm: URLB's actor trunk)",
           name='actor_trunk', choices=ACTOR_TRUNKS),
    Option('agent.actor.agents', 'the actors the remedies apply to: every TD3 actor of the '
           'run (all) or the int actor only', name='actor_remedy_on',
           choices=ACTOR_REMEDY_AGENTS),
    Option('agent.intrinsic.model', 'intrinsic reward model', name='intrinsic',
           choices=INTRINSIC_MODELS),
    Option('agent.intrinsic.hidden', "intrinsic model's widths (A.4.1: 256 256)",
           name='intrinsic_hidden'),
    Option('agent.intrinsic.lr', "intrinsic model's Adam learning rate (A.4.1)",
           name='intrinsic_lr', low=1e-12, high=1.0),
    Option('agent.intrinsic.batch_fraction', 'share of each batch the intrinsic model trains '
           'on (A.1)', name='intrinsic_batch_fraction', low=1e-6, high=1.0),
    Option('agent.intrinsic.ensemble_size', "Disagreement's ensemble size",
           name='ensemble_size', low=2),
    Option('agent.intrinsic.feature_dim', "ICM's feature size", name='feature_dim', low=1),
    Option('agent.intrinsic.icm_forward_weight', 'ICM: (1 - w) x inverse + w x forward loss',
           name='icm_forward_weight', low=0.0, high=1.0),
    Option('agent.intrinsic.target', "what Disagreement's and Dynamics' forward models predict: "
           "next_obs (as the official code) or delta (s' - s)", name='intrinsic_target',
           choices=INTRINSIC_TARGETS),
    Option('agent.eipo.hidden', "eipo's value and actor widths (A.4.2)", name='eipo_hidden',
           graph="the on-policy learner node's `hidden` is eipo's widths"),
    Option('agent.eipo.lr', "eipo's Adam learning rate (A.4.2)", name='eipo_lr',
           low=1e-12, high=1.0),
    Option('agent.eipo.num_envs', 'eipo: parallel envs (A.4.2)', name='eipo_num_envs',
           graph='the actors are the envs: --actors'),
    Option('agent.eipo.num_steps', 'eipo: rollout length per env (A.4.2)',
           name='eipo_num_steps', graph="the learner's rollout_steps: each actor's steps per "
           'rollout'),
    Option('agent.eipo.minibatch', 'eipo: minibatch (A.4.2)', name='eipo_minibatch', low=1),
    Option('agent.eipo.epochs', 'eipo: epochs per rollout (A.4.2)', name='eipo_epochs', low=1),
    Option('agent.eipo.gamma', 'eipo: discount', name='eipo_gamma', low=0.0, high=1.0),
    Option('agent.eipo.gae_lambda', "eipo: GAE's lambda", name='eipo_gae_lambda', low=0.0,
           high=1.0),
    Option('agent.eipo.clip', "eipo: PPO's ratio clip", name='eipo_clip', low=1e-6, high=1.0),
    Option('agent.eipo.value_coef', 'eipo: value loss weight', name='eipo_value_coef',
           low=0.0),
    Option('agent.eipo.entropy_coef', 'eipo: entropy bonus weight', name='eipo_entropy_coef',
           low=0.0),
    Option('agent.eipo.max_grad_norm', 'eipo: gradient norm clip', name='eipo_max_grad_norm',
           low=0.0),
    Option('agent.eipo.alpha', "eipo: the multiplier's initial value", name='eipo_alpha'),
    Option('agent.eipo.alpha_lr', "eipo: the multiplier's learning rate", name='eipo_alpha_lr',
           low=0.0),
    Option('agent.eipo.alpha_grad_clip', "eipo: clip of the multiplier's gradient",
           name='eipo_alpha_grad_clip', low=0.0),
    Option('agent.eipo.switch_rule', "eipo's stage switch: compare the raw objective means "
           "or, as the official code, the means after normalising them", name='eipo_switch',
           choices=EIPO_SWITCH_RULES),
    Option('truncation.truncation_p', 'DEXR: initial probability of handing over to int '
           'before each step (A.1: 1 - gamma); set at runtime, p restarts from it',
           node='policy', low=0.0, high=1.0, runtime=True),
    Option('truncation.truncation_p_final', 'floor of p (A.1: 1/H; A.5 per task)',
           node='policy', low=0.0, high=1.0, runtime=True),
    Option('truncation.truncation_decay_start', "the run's env step (all actors) from which p "
           'falls (default: the end of the random warm-up)', node='policy', low=0,
           runtime=True),
    Option('truncation.truncation_decay_steps', "p falls geometrically over this many of the "
           "run's env steps to its floor (default: the rest of the budget; 0: constant)",
           node='policy', low=0, runtime=True),
)
BY_PATH = {o.path: o for o in OPTIONS}
GRAPH_OPTIONS = tuple(o for o in OPTIONS if not o.graph)


def leaf_paths(cls=RunConfig, prefix=''):
    """Every leaf field of a config dataclass, dotted."""
    out = []
    for f in fields(cls):
        default = getattr(cls(), f.name)
        if is_dataclass(default):
            out += leaf_paths(type(default), f'{prefix}{f.name}.')
        else:
            out.append(prefix + f.name)
    return out


def get_path(cfg, path):
    for part in path.split('.'):
        cfg = getattr(cfg, part)
    return cfg


def set_path(cfg, path, value):
    """A copy of the frozen config with the dotted field set (tuples for lists)."""
    head, _, rest = path.partition('.')
    if rest:
        return replace(cfg, **{head: set_path(getattr(cfg, head), rest, value)})
    default = getattr(cfg, head)
    if isinstance(default, tuple):
        value = tuple(value)
    elif isinstance(default, float) and not isinstance(value, bool):
        value = float(value)
    return replace(cfg, **{head: value})


def node_options(node):
    return tuple(o for o in GRAPH_OPTIONS if o.node == node)


def node_params(cfg, node):
    """{parameter: value} of a RunConfig for one of the graph's nodes (lists for tuples)."""
    return {o.param: (list(v) if isinstance(v, tuple) else v)
            for o in node_options(node) for v in (get_path(cfg, o.path),)}


def config_from_params(values, base=None):
    """A RunConfig from {parameter: value} of the graph's options (those given)."""
    cfg = base or RunConfig()
    for o in GRAPH_OPTIONS:
        if o.param in values:
            cfg = set_path(cfg, o.path, values[o.param])
    return cfg


def add_run_flags(parser, graph=False, skip=()):
    """A flag per option (per graph option for the bringup), default None: "not given", so a
    config file and the per-task defaults (A.1, A.5) still apply beneath the flags."""
    for o in (GRAPH_OPTIONS if graph else OPTIONS):
        if o.path in skip:
            continue
        default = o.default()
        kwargs = {'help': o.help, 'dest': o.dest}
        if isinstance(default, tuple):
            kwargs.update(type=int, nargs='+')
        elif o.choices:
            kwargs['choices'] = o.choices
        else:
            kwargs['type'] = type(default)
        parser.add_argument(o.flag, **kwargs)
    return parser


def add_replay_flags(parser):
    """--replay-from and --replay-key-dir: offline data for the buffer, the same in train and
    bringup (not RunConfig fields: an input of this run, not a setting it records)."""
    parser.add_argument('--replay-from', metavar='BAG',
                        help='a rosbag2 bag (bringup --record) whose transitions fill the replay '
                        'buffer before training: offline data as a warm start, checked row by '
                        'row')
    parser.add_argument('--replay-key-dir', metavar='DIR',
                        help="with --replay-from, the recording run's key directory (<run "
                        "dir>/keys): rows its actors did not tag are refused")
    return parser


def flags_given(args, graph=False):
    """{path: value} of the option flags set on the command line."""
    return {o.path: getattr(args, o.dest) for o in (GRAPH_OPTIONS if graph else OPTIONS)
            if getattr(args, o.dest, None) is not None}


__all__ = ['add_run_flags', 'add_replay_flags', 'flags_given', 'Option', 'OPTIONS', 'BY_PATH', 'GRAPH_OPTIONS', 'leaf_paths', 'get_path',
           'set_path', 'node_options', 'node_params', 'config_from_params']
