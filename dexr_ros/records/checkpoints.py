"""The run checkpoint: one schema for every trainer, built, read and upgraded here.

Every trainer writes the same fields (`checkpoint_state`): the run's config, its learner's
state, its env steps and episodes, and the counters the learner node continues from; a trainer
adds only the fields of its own resume (`TRAINER_FIELDS`). `trainer` names who wrote it, so a
reader asks instead of guessing from what a checkpoint holds. Older formats are read as
today's (`upgraded_checkpoint`); an unknown one is refused in one line.
"""
from pathlib import Path

import torch

# 1: every layout written before the field existed (the in-process runner's, EIPO's and the
# learner node's, told apart by what they hold); 2: the same layouts, stamped; 3: one schema,
# with `trainer` and `counters` in every checkpoint.
CHECKPOINT_FORMAT = 3
READABLE_FORMATS = (1, 2, 3)

# Who wrote it, and the fields of its own beside the shared ones:
# - in_process: PopulationTrainer (train, populations, grids): exact resume state, fp32
#   masters' precision and device;
# - eipo: the in-process on-policy runner;
# - graph: a learner node of the ROS graph (off- or on-policy), its run id.
TRAINER_FIELDS = {'in_process': {'schedule', 'precision', 'device', 'resume'},
                  'eipo': set(),
                  'graph': {'run_id'}}
# The counters every checkpoint holds; a learner node may add its own (the on-policy one's
# stale transitions).
COUNTERS = ('received', 'lost', 'duplicates', 'episodes', 'version', 'actor_ids',
            'actor_steps')


class CheckpointError(ValueError):
    """A checkpoint this code cannot continue or read: one line naming its format and what to
    do."""


def in_process_counters(env_steps, episodes):
    """A runner's counters: its env steps and episodes, no actor heard yet (what the learner
    node continues from when it takes the run over)."""
    return {'received': int(env_steps), 'lost': 0, 'duplicates': 0, 'episodes': int(episodes),
            'version': 0, 'actor_ids': [], 'actor_steps': []}


def checkpoint_state(trainer, *, config, learner, env_steps, episodes, counters=None, **own):
    """The checkpoint of a `trainer` (TRAINER_FIELDS): the shared fields, then its own."""
    if trainer not in TRAINER_FIELDS:
        raise ValueError(f'unknown trainer {trainer!r}; choose from {tuple(TRAINER_FIELDS)}')
    extra = set(own) - TRAINER_FIELDS[trainer]
    if extra:
        raise ValueError(f'the {trainer} trainer writes no field(s) {sorted(extra)}')
    counters = in_process_counters(env_steps, episodes) if counters is None else counters
    missing = set(COUNTERS) - set(counters)
    if missing:
        raise ValueError(f'checkpoint counters without {sorted(missing)}')
    return {'format': CHECKPOINT_FORMAT, 'trainer': trainer, 'config': config,
            'learner': learner, 'env_steps': int(env_steps), 'episodes': int(episodes),
            'counters': counters, **own}


def load_checkpoint(path):
    """A run's checkpoint in today's schema, whoever wrote it. Our own files only (a local
    file we wrote); weights_only refuses arbitrary code. A format this code does not know is
    refused (CheckpointError)."""
    ckpt = torch.load(path, map_location='cpu', weights_only=True)
    version = ckpt.get('format', 1) if isinstance(ckpt, dict) else None
    if version not in READABLE_FORMATS:
        raise CheckpointError(
            f'{path}: checkpoint format {version}, which this dexr_ros does not read (it reads '
            f'formats {READABLE_FORMATS[0]}-{READABLE_FORMATS[-1]}): continue the run with the '
            'dexr_ros that wrote it, or train it again')
    if 'learner' not in ckpt or 'config' not in ckpt:
        raise CheckpointError(f'{path}: checkpoint format {version} without a learner state '
                              'or config: not a run checkpoint of dexr_ros; train it again')
    return upgraded_checkpoint(ckpt)


def upgraded_checkpoint(ckpt):
    """Today's schema of a readable checkpoint (formats 1 and 2 told their trainer by what
    they held: counters without resume state, the learner node's)."""
    ckpt = dict(ckpt)
    if ckpt.get('format', 1) < 3:
        graph = 'counters' in ckpt and 'resume' not in ckpt
        in_process = 'schedule' in ckpt or 'resume' in ckpt
        ckpt['trainer'] = 'graph' if graph else 'in_process' if in_process else 'eipo'
        if not graph:
            ckpt['counters'] = in_process_counters(ckpt.get('env_steps', 0),
                                                   ckpt.get('episodes', 0))
        ckpt.setdefault('env_steps', ckpt['counters']['received'])
        # (the learner node's counters held no episodes before 2d082a2)
        ckpt.setdefault('episodes', ckpt['counters'].get('episodes', 0))
        ckpt['format'] = CHECKPOINT_FORMAT
    if 'resume' in ckpt and 'rngs' in ckpt['resume']:
        # An earlier layout: the generators in one "rngs" dict, the warm-up count beside them.
        r = ckpt['resume']
        rngs = r['rngs']
        ckpt['resume'] = {**r, 'sampler': rngs['sampler'],
                          'selector': {**r['selector'], 'rng': rngs['switch']},
                          'explore': {'steps': r['explore_steps'], 'rng': rngs['explore']}}
    return ckpt


def load_trained(run_dir, purpose='load'):
    """(config, checkpoint, learner) of a run directory's checkpoint: the TD3 family's learner
    (a compiled run's as the fast one) or EIPO's, with the checkpoint's weights. `purpose`
    names the caller in the error for a run without a checkpoint."""
    from ..core.algorithms import make_learner
    from ..core.config import ON_POLICY, RunConfig, from_dict, replace
    from ..core.tasks import task_spaces
    path = Path(run_dir) / 'checkpoint.pt'
    if not path.is_file():
        raise ValueError(f'{run_dir} has no checkpoint.pt to {purpose}')
    ckpt = load_checkpoint(path)
    cfg = from_dict(RunConfig, ckpt['config'])
    obs_dim, act_dim, high = task_spaces(cfg.task)
    if cfg.agent.algorithm in ON_POLICY:
        from ..core.eipo import EipoLearner
        learner = EipoLearner(obs_dim, act_dim, cfg.agent, torch.Generator())
    else:
        agent = replace(cfg.agent, impl='fast' if cfg.agent.impl == 'compiled' else
                        cfg.agent.impl)
        learner = make_learner(obs_dim, act_dim, high, agent)
    learner.load_state_dict(ckpt['learner'])
    return cfg, ckpt, learner
