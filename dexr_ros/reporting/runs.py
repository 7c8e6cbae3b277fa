"""A run's record as the analysis reads it: its config, evaluations, training log and
episodes, from a run directory or from the kept data of the results page."""
import csv
import gzip
import json
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from ..core.config import ActorLossConfig, from_dict, is_maze
from ..records.runio import recorded_cpu


@dataclass
class Run:
    path: Path
    task: str
    algorithm: str
    intrinsic: str
    beta: float
    seed: int
    truncation: tuple
    via_ros: bool = False
    precision: str = 'fp32'
    hidden: tuple = (256, 256)      # actor/critic widths (EIPO's policy's for eipo)
    evals: dict = field(default_factory=dict)
    train: dict = field(default_factory=dict)
    start_steps: int = 0
    eipo_switch: str = 'raw'        # EIPO's stage-switch rule (EipoConfig.switch_rule)
    cpu: str = ''                   # the host it ran on (summary.json; '' where not recorded)
    actor: str = ''                 # the actors' remedies (ActorLossConfig.label; '': TD3's)
    # what Disagreement's and Dynamics' models predict (a record without it predates s')
    intrinsic_target: str = 'next_obs'

    def int_share(self):
        """DEXR: the share of the learning phase's env steps (after the random warm-up) that
        int acted, from episodes.csv (ext_steps is each episode's ext prefix): is the switch
        active? NaN where the run kept no episodes."""
        ep = read_csv(self.path / 'episodes.csv')
        if 'ext_steps' not in ep or not len(ep['length']):
            return float('nan')
        learning = ep['env_steps'] > self.start_steps
        total = ep['length'][learning].sum()
        return float((ep['length'] - ep['ext_steps'])[learning].sum() / total) if total \
            else float('nan')

    def goal_episodes(self, by_ext=False):
        """A maze's training episodes that reached the goal (an episode ends there), from
        episodes.csv; `by_ext`: only those the exploitation actor drove to the goal itself, with
        no handover to int (switched 0): in DEXR, did ext reach the goal, or int after the
        switch? NaN where the run kept no episodes."""
        ep = read_csv(self.path / 'episodes.csv')
        if 'success' not in ep or not len(ep['success']) or by_ext and 'switched' not in ep:
            return float('nan')
        # The random warm-up's steps are logged as ext's: left out, as int_share does.
        reached = (ep['success'] > 0) & (ep['env_steps'] > self.start_steps)
        return float((reached & (ep['switched'] == 0)).sum() if by_ext else reached.sum())

    @property
    def is_maze(self):
        return is_maze(self.task)

    @property
    def suffix(self):
        """How the run was trained, when not the default: ' bf16', ' via ROS'."""
        return (f' {self.precision}' if self.precision != 'fp32' else '') + \
            (' via ROS' if self.via_ros else '') + \
            (f' ({self.eipo_switch} switch)' if self.eipo_switch != 'raw' else '') + \
            (f' [{self.actor}]' if self.actor else '')

    @property
    def label(self):
        name = 'td3' if self.algorithm == 'td3' else f'{self.algorithm} ({self.intrinsic})'
        return name + self.suffix

    def score_key(self):
        return 'success_rate' if self.is_maze else 'mean_return'

    def final_score(self):
        values = self.evals.get(self.score_key())
        return float(values[-1]) if values is not None and len(values) else float('nan')

    def mean_score(self):
        """Mean over all evaluations after the warm-up: the normalised area under the curve."""
        values = self.evals.get(self.score_key())
        steps = self.evals.get('env_steps')
        if values is None or not len(values):
            return float('nan')
        return float(np.nanmean(values[steps > steps.min()] if len(values) > 1 else values))

    def swing(self):
        """How much the score moves from one evaluation to the next over the run's second
        half: the mean |change| (A.2.1's "unstable performance"); NaN with fewer than two
        evaluations there."""
        values, steps = self.evals.get(self.score_key()), self.evals.get('env_steps')
        if values is None or len(values) < 2:
            return float('nan')
        late = values[steps >= steps.max() / 2]
        return float(np.mean(np.abs(np.diff(late)))) if len(late) > 1 else float('nan')


def read_csv(path):
    """A CSV as {column: float array} (NaN where not a number); `path` or, as the page keeps
    long logs, `path`.gz. {} if neither is there."""
    path = Path(path)
    if path.is_file():
        opened = open(path, newline='')
    elif path.with_name(path.name + '.gz').is_file():
        opened = gzip.open(path.with_name(path.name + '.gz'), 'rt', newline='')
    else:
        return {}
    with opened as f:
        rows = list(csv.DictReader(f))
    out = defaultdict(list)
    for row in rows:
        for k, v in row.items():
            try:
                out[k].append(float(v))
            except (TypeError, ValueError):
                out[k].append(float('nan'))
    return {k: np.asarray(v) for k, v in out.items()}


def schedule_of(trunc):
    """A run's truncation schedule as (p, p_final, decay_steps); a run recorded while p
    decayed per episode (before p followed the step count) as (p, p_final, decay, 'per
    episode'): superseded, and told apart from the step schedule everywhere it is shown."""
    if 'truncation_decay' in trunc:
        decay = float(trunc['truncation_decay'])
        if decay < 1.0:
            return (trunc['truncation_p'], trunc['truncation_p_final'], decay, 'per episode')
        return (trunc['truncation_p'], trunc['truncation_p_final'], 0)
    return (trunc['truncation_p'], trunc['truncation_p_final'], trunc['truncation_decay_steps'])


def schedule_label(schedule):
    if len(schedule) == 4:
        return 'p={:g}/{:g}/x{:g} per episode'.format(*schedule[:3])
    return 'p={:g}/{:g} over {:g} steps'.format(*schedule)


def short_schedule(schedule):
    """'0.1' for a constant p, '0.1 -> 0.001 over 29k' for one falling over 29k env steps."""
    p, p_final, steps = schedule[0], schedule[1], schedule[2]
    if p_final == p or not steps:
        return f'{p:g}'
    return f'{p:g} -> {p_final:g} over {steps / 1000:g}k' if len(schedule) == 3 else \
        f'{p:g} -> {p_final:g}, x{steps:g} per episode'


def load_runs(root):
    """Every finished run under root (a directory with summary.json and config.yaml)."""
    runs = []
    for summary in sorted(Path(root).rglob('summary.json')):
        path = summary.parent
        cfg = yaml.safe_load((path / 'config.yaml').read_text())
        meta = json.loads(summary.read_text())
        agent, trunc = cfg['agent'], cfg['truncation']
        explicit = meta.get('truncation')
        # The grid's name for the algorithm (sb3_td3 trains from a td3 config).
        runs.append(Run(path=path, task=cfg['task'],
                        algorithm=meta.get('algorithm', agent['algorithm']),
                        intrinsic=agent['intrinsic']['model'], beta=float(agent['beta']),
                        seed=int(cfg['seed']), via_ros=bool(meta.get('via_ros', False)),
                        precision=str(cfg.get('precision', meta.get('precision', 'fp32'))),
                        hidden=tuple(agent['eipo' if agent['algorithm'] == 'eipo'
                                           else 'td3']['hidden']),
                        truncation=tuple(explicit) if explicit else schedule_of(trunc),
                        start_steps=int(cfg.get('start_steps', 0)),
                        eipo_switch=str(agent.get('eipo', {}).get('switch_rule', 'raw')),
                        cpu=str(meta.get('cpu', '') or recorded_cpu(path)),
                        actor=from_dict(ActorLossConfig, agent.get('actor') or {}).label,
                        intrinsic_target=str(agent['intrinsic'].get('target', 'delta')),
                        evals=dedup_last(read_csv(path / 'evaluations.csv')),
                        train=read_csv(path / 'train.csv')))
    return runs


def dedup_last(evals):
    """The runner logs the final evaluation twice at the last step; keep one row per step."""
    if 'env_steps' not in evals:
        return evals
    steps = evals['env_steps']
    keep = np.ones(steps.size, bool)
    keep[:-1] = steps[1:] != steps[:-1]
    return {k: v[keep] for k, v in evals.items()}


def maze_geometry(task):
    from ..core.tasks import MAZES
    grid = MAZES[task[len('PointMaze-'):]]
    rows, cols = len(grid), len(grid[0])
    return grid, rows, cols


def coverage_of(run):
    """(share of the free maze visited by the collected data, collection episodes that reached
    the goal, collection episodes) of a PointMaze run; None without its visits.npz. A run's
    kept data (docs/results/data) holds the numbers in coverage.json instead."""
    if (run.path / 'coverage.json').is_file() and not (run.path / 'visits.npz').is_file():
        c = json.loads((run.path / 'coverage.json').read_text())
        return c['share'], c['goal_hits'], c['episodes']
    if not run.is_maze or not (run.path / 'visits.npz').is_file():
        return None
    grid, rows, cols = maze_geometry(run.task)
    xy = np.load(run.path / 'visits.npz')['xy']
    bins = 4   # quarter-cell bins
    ix = np.clip(((xy[:, 0] + cols / 2) * bins).astype(int), 0, cols * bins - 1)
    iy = np.clip(((rows / 2 - xy[:, 1]) * bins).astype(int), 0, rows * bins - 1)
    free = np.kron(np.array([[c != 1 for c in row] for row in grid]), np.ones((bins, bins)))
    seen = np.zeros_like(free, bool)
    seen[iy, ix] = True
    share = float((seen & free.astype(bool)).sum() / free.sum())
    eps = read_csv(run.path / 'episodes.csv')
    return share, int(np.nansum(eps.get('success', np.zeros(0)))), len(eps.get('success', []))


def _cell_identity(r):
    steps = r.evals.get('env_steps')
    budget = int(steps.max()) if steps is not None and len(steps) else 0
    return (r.task, budget, tuple(r.hidden), r.algorithm, r.intrinsic, r.beta, r.actor,
            r.suffix, tuple(r.truncation))


def current_models(runs):
    """(kept, superseded): runs whose intrinsic model predicted s' - s (the records before the
    s' target) are left out where the same cell ran again with the model predicting s', so no
    cell pools the two models. td3 has no intrinsic model: its runs are always kept."""
    newer = {_cell_identity(r) for r in runs
             if r.algorithm != 'td3' and r.intrinsic_target == 'next_obs'}
    superseded = [r for r in runs if r.algorithm != 'td3' and r.intrinsic_target != 'next_obs'
                  and _cell_identity(r) in newer]
    gone = {id(r) for r in superseded}
    return [r for r in runs if id(r) not in gone], superseded
