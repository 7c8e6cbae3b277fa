"""What a grid file means: its cells expanded into RunSpecs, each RunSpec's RunConfig by the one
resolver (core/resolve.py), and runs of one shape packed into population jobs.

A RunSpec names a run (its variant and directory, <root>/<task>/<variant>/s<seed>: kept data in
docs/results/data depends on these names) and holds what the grid set for it. Its fields are
named as the run options' parameters (core/options.py), so each reaches its RunConfig field by
that name, on top of the grid's `config` (RunConfig fields, or a run's config.yaml), as flags
reach theirs on top of `train --config`.
"""
import fnmatch
import itertools
from dataclasses import dataclass, fields
from pathlib import Path

import yaml

from ..core.config import (ALGORITHMS, EIPO_SWITCH_RULES, INTRINSIC_TARGETS, PRECISIONS,
                           ActorLossConfig, RunConfig, from_dict, is_maze, to_dict)
from ..core.options import OPTIONS
from ..core.resolve import resolve_run, split_record

# Algorithms without an intrinsic reward; sb3_td3 is stable-baselines3's TD3, the peer of ours.
NO_INTRINSIC = ('td3', 'sb3_td3')
# A grid runs one job per core: torch's intra-op threads would only fight over them. Where
# the grid's `config` sets threads, that wins.
GRID_THREADS = 1
BY_PARAM = {o.param: o for o in OPTIONS}
_DEFAULT = RunConfig()


@dataclass(frozen=True)
class RunSpec:
    task: str
    algorithm: str
    intrinsic: str
    beta: float
    seed: int
    steps: int
    # (p, p_final, decay_steps): p falls from the end of the warm-up over decay_steps env
    # steps (TruncationSchedule); None: the task's A.5 schedule over the budget.
    truncation: tuple = None
    # The grid's own settings (None: the config's, or the task's per-task default).
    start_steps: int = None
    eval_every: int = None
    eval_episodes: int = None
    hidden: tuple = None
    intrinsic_hidden: tuple = None
    impl: str = None
    via_ros: bool = False         # train through the ROS graph (bringup) instead of in-process
    precision: str = 'fp32'       # matmul precision of the TD3 family's learner (fp32, bf16)
    eipo_switch: str = _DEFAULT.agent.eipo.switch_rule
    intrinsic_target: str = _DEFAULT.agent.intrinsic.target
    # The actors' update (ActorLossConfig, issue 46): ((field, value), ...) away from TD3's.
    actor: tuple = ()
    # The grid's `config`, ((dotted path, value), ...): RunConfig values beneath all the above.
    config: tuple = ()

    @property
    def actor_loss(self):
        return ActorLossConfig(**dict(self.actor))

    @property
    def variant(self):
        if self.algorithm in NO_INTRINSIC:
            name = self.algorithm
        else:
            name = f'{self.algorithm}-{self.intrinsic}-b{self.beta:g}'
            if self.intrinsic_target != 'next_obs' and self.intrinsic != 'icm':
                name += f'-{self.intrinsic_target}'
        if self.truncation is not None and self.algorithm == 'dexr':
            p, p_final, decay_steps = self.truncation
            name += f'-p{p:g}-f{p_final:g}-d{decay_steps:g}'
        if self.actor:
            name += '-' + self.actor_loss.label
        if self.precision != 'fp32':
            name += f'-{self.precision}'
        if self.algorithm == 'eipo' and self.eipo_switch != 'raw':
            name += f'-{self.eipo_switch}-switch'
        return name + ('-ros' if self.via_ros else '')

    def directory(self, root):
        return Path(root) / self.task / self.variant / f's{self.seed}'


def run_config(spec):
    """The RunConfig of a RunSpec: the grid's config, then the spec's fields by their option
    names, resolved as `train --config` resolves its file and flags."""
    values = _nested(spec.config)
    values.setdefault('threads', GRID_THREADS)
    flags = {BY_PARAM[f.name].path: getattr(spec, f.name) for f in fields(spec)
             if f.name in BY_PARAM and getattr(spec, f.name) is not None}
    flags.update({f'agent.actor.{k}': v for k, v in spec.actor})
    cfg = resolve_run(values, flags)
    if spec.truncation is None:
        return cfg
    # A grid's schedule falls from the end of the warm-up, wherever that is for the task.
    p, p_final, decay_steps = spec.truncation
    return resolve_run(values, {**flags, 'truncation.truncation_p': p,
                                'truncation.truncation_p_final': p_final,
                                'truncation.truncation_decay_start': cfg.start_steps,
                                'truncation.truncation_decay_steps': decay_steps})


def _frozen(values, prefix=''):
    """A nested mapping as sorted ((dotted path, value), ...), lists as tuples: hashable."""
    out = []
    for k, v in sorted(values.items()):
        if isinstance(v, dict):
            out += _frozen(v, f'{prefix}{k}.')
        else:
            out.append((prefix + k, tuple(v) if isinstance(v, list) else v))
    return tuple(out)


def _nested(pairs):
    out = {}
    for path, value in pairs:
        *heads, leaf = path.split('.')
        d = out
        for h in heads:
            d = d.setdefault(h, {})
        d[leaf] = list(value) if isinstance(value, tuple) else value
    return out


def grid_config(entry):
    """The grid's `config`: a mapping of RunConfig fields or the path of a YAML file of them
    (a run's config.yaml too); checked here, before anything is written."""
    if entry is None:
        return {}
    if isinstance(entry, str):
        try:
            entry = yaml.safe_load(Path(entry).read_text()) or {}
        except (OSError, yaml.YAMLError) as e:
            raise ValueError(f"cannot read the grid's config {entry}: {e}") from None
    values, _ = split_record(entry, "the grid's config")
    from_dict(RunConfig, values).validate()       # unknown keys, bad values: named now
    return values


def _actor_remedy(value, alg):
    """A grid cell's `actor` entry (a mapping of ActorLossConfig's fields) as RunSpec.actor."""
    if not isinstance(value, dict):
        raise ValueError(f"a grid cell's actor entry is a mapping of {ActorLossConfig.__name__}"
                         f' fields (preact_penalty, q_term, bounds, agents, trunk), got {value!r}')
    cfg = from_dict(ActorLossConfig, value).validate(alg)
    plain = ActorLossConfig()
    return tuple((k, getattr(cfg, k)) for k in sorted(value) if getattr(cfg, k) !=
                 getattr(plain, k)) if cfg.active else ()


def _truncation_triple(t):
    """A grid's truncation schedule: [p, p_final, decay_steps] (p falls over decay_steps env
    steps from the end of the warm-up; 0: constant)."""
    if not isinstance(t, (list, tuple)) or len(t) != 3 or float(t[2]) != int(t[2]):
        raise ValueError(f'a truncation schedule is [p, p_final, decay_steps (whole env '
                         f'steps)], got {t!r}')
    return float(t[0]), float(t[1]), int(t[2])


def _as_list(value, default):
    if value is None:
        return list(default)
    return list(value) if isinstance(value, (list, tuple)) else [value]


CELL_KEYS = {'tasks', 'algorithms', 'intrinsic', 'beta', 'truncation', 'via_ros', 'seeds',
             'precision', 'eipo_switch', 'intrinsic_target', 'actor'}
# The grid's settings for all its runs, each a RunSpec field (and so a run option) by name.
GRID_KEYS = ('start_steps', 'eval_every', 'eval_episodes', 'impl', 'hidden', 'intrinsic_hidden')


def expand_grid(grid):
    """Every RunSpec of a grid dict (the YAML file), td3 once regardless of beta/intrinsic.
    A cell's unset entries are the grid's `config` values (RunConfig's defaults without it)."""
    if not isinstance(grid, dict) or not isinstance(grid.get('cells', []), list) or \
            not all(isinstance(c, dict) for c in grid.get('cells', [])):
        raise ValueError('a grid file is a mapping whose `cells` is a list of mappings '
                         '(see config/experiments/small.yaml)')
    values = grid_config(grid.get('config'))
    base = from_dict(RunConfig, values)
    seeds = _as_list(grid.get('seeds'), [base.seed])
    budgets = grid.get('budget', {})
    common = {k: (tuple(grid[k]) if isinstance(grid[k], list) else grid[k])
              for k in GRID_KEYS if k in grid}
    targets = _as_list(grid.get('intrinsic_target'), [base.agent.intrinsic.target])
    specs, seen = [], set()
    for cell in grid.get('cells', []):
        unknown = set(cell) - CELL_KEYS
        if unknown:
            raise ValueError(f'unknown keys in a grid cell: {sorted(unknown)}')
        truncs = [_truncation_triple(t) for t in cell.get('truncation', [])] or [None]
        precisions = _as_list(cell.get('precision'), [grid.get('precision', 'fp32')])
        switches = _as_list(cell.get('eipo_switch'), [base.agent.eipo.switch_rule])
        remedies = _as_list(cell.get('actor'), [{}])
        tasks = _as_list(cell.get('tasks'), [base.task] if values else [])
        for task, alg, model, beta, trunc, precision, switch, target, remedy, seed in \
                itertools.product(
                    tasks, _as_list(cell.get('algorithms'), [base.agent.algorithm]),
                    _as_list(cell.get('intrinsic'), [base.agent.intrinsic.model]),
                    _as_list(cell.get('beta'), [base.agent.beta]), truncs, precisions,
                    switches, _as_list(cell.get('intrinsic_target'), targets), remedies,
                    _as_list(cell.get('seeds'), seeds)):
            _check_cell(alg, precision, switch, target)
            family = 'PointMaze' if is_maze(task) else 'locomotion'
            steps = int(budgets.get(task, budgets.get(family, grid.get('steps', base.steps))))
            if alg in NO_INTRINSIC:
                model, beta, target = 'disagreement', 0.0, 'next_obs'
            elif model == 'icm':
                target = 'next_obs'    # ICM predicts its own features: no target to choose
            spec = RunSpec(task, alg, model, float(beta), int(seed), steps,
                           trunc if alg == 'dexr' else None, **common,
                           via_ros=bool(cell.get('via_ros', False)), precision=precision,
                           # (the switch rule is eipo's: other runs keep the config's)
                           eipo_switch=switch if alg == 'eipo' else None,
                           intrinsic_target=target,
                           actor=() if alg in ('eipo', 'sb3_td3') else _actor_remedy(remedy, alg),
                           config=_frozen(values))
            if spec not in seen:
                seen.add(spec)
                specs.append(spec)
    return specs


def _check_cell(alg, precision, switch, target):
    if target not in INTRINSIC_TARGETS:
        raise ValueError(f'unknown intrinsic_target {target!r} in a grid; choose from '
                         f'{INTRINSIC_TARGETS}')
    if switch not in EIPO_SWITCH_RULES:
        raise ValueError(f'unknown eipo_switch {switch!r} in a grid cell; choose from '
                         f'{EIPO_SWITCH_RULES}')
    if alg not in ALGORITHMS + NO_INTRINSIC:
        raise ValueError(f'unknown algorithm {alg!r} in a grid cell; choose from '
                         f'{sorted(set(ALGORITHMS + NO_INTRINSIC))}')
    if precision not in PRECISIONS:
        raise ValueError(f'unknown precision {precision!r} in a grid cell; choose '
                         f'from {PRECISIONS}')
    if precision != 'fp32' and alg in ('eipo', 'sb3_td3'):
        raise ValueError(f'{alg} trains in fp32 only; precision {precision} is for '
                         'the TD3 family')


def shape_of(spec):
    """What members of one population job must share (they may differ in seed, beta and
    truncation schedule)."""
    return (spec.task, spec.algorithm, spec.intrinsic, spec.hidden, spec.intrinsic_hidden,
            spec.steps, spec.start_steps, spec.eval_every, spec.eval_episodes, spec.impl,
            spec.precision, spec.intrinsic_target, spec.actor, spec.config)


def selected(specs, patterns):
    """The runs named '<task>/<variant>/s<seed>' that match one of the fnmatch `patterns`
    (every run with none): a part of a grid run first, the rest left for later."""
    if not patterns:
        return list(specs)
    names = [f'{s.task}/{s.variant}/s{s.seed}' for s in specs]
    hits = [[fnmatch.fnmatchcase(n, p) for p in patterns] for n in names]
    # Each pattern must name a run: a typo in one of several would drop its part unseen.
    dead = [p for j, p in enumerate(patterns) if not any(h[j] for h in hits)]
    if dead:
        raise ValueError(f'--only {" ".join(dead)} matches none of the grid\'s runs (named '
                         f'<task>/<variant>/s<seed>, e.g. {names[0] if names else "-"})')
    return [s for s, h in zip(specs, hits) if any(h)]


def pack_jobs(specs, population=1):
    """Group runs of one shape into population jobs of at most `population` members;
    via_ros runs and the reference learner stay jobs of one."""
    if population < 1:
        raise ValueError(f'population must be >= 1, got {population}')
    jobs, groups = [], {}
    for spec in specs:
        impl = spec.impl or dict(spec.config).get('agent.impl', _DEFAULT.agent.impl)
        if spec.via_ros or impl == 'reference' or spec.algorithm in ('sb3_td3', 'eipo') \
                or population == 1:
            jobs.append((spec,))
        else:
            groups.setdefault(shape_of(spec), []).append(spec)
    for group in groups.values():
        jobs.extend(tuple(group[i:i + population]) for i in range(0, len(group), population))
    return jobs


def via_ros_config(spec):
    """The bringup's --config of a via_ros cell: the same RunConfig the in-process path trains
    (the bringup gives each node its part), and the cell's precision."""
    return {**to_dict(run_config(spec)), 'precision': spec.precision}


__all__ = ['NO_INTRINSIC', 'GRID_THREADS', 'RunSpec', 'run_config', 'expand_grid', 'shape_of',
           'pack_jobs', 'grid_config', 'via_ros_config']
