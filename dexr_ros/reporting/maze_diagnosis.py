"""Where a PointMaze run's explorer went, and why (issue 39).

From a run directory's replay.npz and checkpoint.pt (a finished run, not the kept CSVs):
- visitation per phase (ext's steps apart from int's) in windows of the run, goal marked;
- per phase: the share of actions at the bounds (|a| > 0.99 x max_action in any dimension),
  of steps near a wall (the ball's centre within WALL_BAND of a wall's face), coverage;
- the final intrinsic model's reward over the maze's cells, and near walls against away;
- each agent's Q at its own late transitions against their realised discounted return
  (r, and for int r + beta x b with b from the final model), and the twin critics' gap, which
  clipped double Q turns into a negative bias on a reward that is ~always 0.

    python -m dexr_ros.reporting.maze_diagnosis RUN_DIR [RUN_DIR ...] --out DIR
"""
import argparse
import json
import re
from pathlib import Path

import numpy as np
import torch

from ..core.replay import PHASE_EXT, PHASE_INT
from ..records.checkpoints import load_trained
from ..records.runio import load_arrays
from .figures import draw_walls
from .plotting import pyplot, save_figure
from .runs import dedup_last, maze_geometry, read_csv

WALL_BAND = 0.15          # the ball (radius 0.1) within 0.05 of touching
BOUND = 0.99              # an action at its bound (x max_action)
HORIZON_LEFT = 500        # gamma^500 = 0.007: a return cut by the episode's end is near exact
LATE_SHARE = 0.2          # "late": the last 20% of the stored data, near the final policy
TIME_WINDOW = 1000        # steps per point of the at-bounds curve over the run
SATURATION = 3.0          # |pre-activation| past which tanh's slope is below 1%


def wall_distance(xy, task):
    """Distance from each point [N, 2] to the nearest wall block's surface."""
    grid, rows, cols = maze_geometry(task)
    best = np.full(len(xy), np.inf)
    for i, row in enumerate(grid):
        for j, cell in enumerate(row):
            if cell != 1:
                continue
            x0, y0 = j - cols / 2, rows / 2 - i - 1
            dx = np.maximum.reduce([x0 - xy[:, 0], np.zeros(len(xy)), xy[:, 0] - (x0 + 1)])
            dy = np.maximum.reduce([y0 - xy[:, 1], np.zeros(len(xy)), xy[:, 1] - (y0 + 1)])
            best = np.minimum(best, np.hypot(dx, dy))
    return best


def _cells(xy, task, bins=4):
    """Each point's quarter cell (row, col), and the free cells' mask."""
    grid, rows, cols = maze_geometry(task)
    ix = np.clip(((xy[:, 0] + cols / 2) * bins).astype(int), 0, cols * bins - 1)
    iy = np.clip(((rows / 2 - xy[:, 1]) * bins).astype(int), 0, rows * bins - 1)
    free = np.kron(np.array([[c != 1 for c in row] for row in grid]), np.ones((bins, bins)))
    return iy, ix, free.astype(bool)


def coverage(xy, task, bins=4):
    """Share of the free maze's quarter cells that xy visits (as runs.coverage_of)."""
    if len(xy) == 0:
        return 0.0
    iy, ix, free = _cells(xy, task, bins)
    seen = np.zeros_like(free)
    seen[iy, ix] = True
    return float((seen & free).sum() / free.sum())


def late_new_cells(xy, late, task):
    """Share of the free quarter cells first reached in the late part (the frontier still
    moving at the end): a frozen explorer reaches none."""
    if not late.any():
        return float('nan')
    iy, ix, free = _cells(xy, task)
    early = np.zeros_like(free)
    early[iy[~late], ix[~late]] = True
    seen = early.copy()
    seen[iy[late], ix[late]] = True
    return float(((seen & ~early) & free).sum() / free.sum())


def episode_ends(replay):
    """Index of the last step of each stored episode: a terminal step, or a step whose next
    observation is not the next row's observation (a time limit, then a reset)."""
    obs, nxt, not_done = replay['obs'], replay['next_obs'], replay['not_done'].reshape(-1)
    jump = np.any(nxt[:-1] != obs[1:], axis=1)
    ends = np.flatnonzero(jump | (not_done[:-1] == 0))
    return np.append(ends, len(obs) - 1)


def discounted_returns(reward, ends, gamma):
    """Per step, sum_k gamma^k r_{t+k} to its episode's end, and the steps left to it."""
    ret, left = np.zeros(len(reward)), np.zeros(len(reward), int)
    start = 0
    for end in ends:
        acc = 0.0
        for t in range(end, start - 1, -1):
            acc = reward[t] + gamma * acc
            ret[t], left[t] = acc, end - t
        start = end + 1
    return ret, left


@torch.no_grad()
def _twin_q(lrn, agent, obs, action):
    """[2, N] Q1, Q2 of agent (index) at obs, action."""
    x = torch.cat([torch.as_tensor(obs), torch.as_tensor(action)], -1)[None]
    slots = torch.tensor([agent * 2, agent * 2 + 1])
    return lrn.critic(x.repeat_interleave(2, dim=0), members=slots).reshape(2, -1).numpy()


def _q_action_gradient(lrn, agent, obs, action):
    """Median |dQ1/da| (the largest component) at obs, action: what the actor follows, and
    what Adam's epsilon is compared with once tanh has flattened it."""
    a = torch.as_tensor(action).clone().requires_grad_(True)
    x = torch.cat([torch.as_tensor(obs), a], -1)[None]
    q = lrn.critic(x, members=torch.tensor([agent * 2]))
    (grad,) = torch.autograd.grad(q.sum(), a)
    return float(grad.abs().max(1).values.median())


@torch.no_grad()
def _intrinsic(lrn, obs, action, nxt, chunk=8192):
    if lrn.intrinsic is None:
        return None
    out = [lrn.intrinsic.reward(torch.as_tensor(obs[i:i + chunk]),
                                torch.as_tensor(action[i:i + chunk]),
                                torch.as_tensor(nxt[i:i + chunk])).numpy()
           for i in range(0, len(obs), chunk)]
    return np.concatenate(out)


def _final_success(run_dir):
    evals = dedup_last(read_csv(Path(run_dir) / 'evaluations.csv'))
    rate = evals.get('success_rate')
    return float(rate[-1]) if rate is not None and len(rate) else float('nan')


def _phases(algorithm):
    return {'ext': PHASE_EXT, 'int': PHASE_INT} if algorithm == 'dexr' else {'all': None}


def diagnose(run_dir):
    """The numbers of one run (a dict), and the arrays its figures need."""
    run_dir = Path(run_dir)
    cfg, _, lrn = load_trained(run_dir, 'diagnose')
    replay = load_arrays(run_dir / 'replay.npz')
    task, gamma = cfg.task, cfg.agent.td3.gamma
    obs, act, nxt = replay['obs'], replay['action'], replay['next_obs']
    reward, phase = replay['reward'].reshape(-1), replay['phase'].reshape(-1)
    n = len(obs)
    high = np.abs(act).max() if n else 1.0
    high = 1.0 if high <= 1.0 + 1e-6 else high
    at_bound = np.any(np.abs(act) > BOUND * high, axis=1)
    near_wall = wall_distance(obs[:, :2], task) < WALL_BAND
    after_warmup = np.arange(n) >= cfg.start_steps
    b = _intrinsic(lrn, obs, act, nxt)
    ends = episode_ends(replay)
    late = np.arange(n) >= int(n * (1 - LATE_SHARE))
    out = {'run': str(run_dir), 'task': task, 'algorithm': cfg.agent.algorithm,
           'intrinsic': cfg.agent.intrinsic.model if lrn.intrinsic is not None else None,
           'target': cfg.agent.intrinsic.target if lrn.intrinsic is not None else None,
           'beta': float(cfg.agent.beta), 'seed': cfg.seed, 'steps': n,
           'int_reward_scale': float(cfg.agent.int_reward_scale),
           'hidden': list(cfg.agent.td3.hidden), 'goal_rewards': int((reward > 0).sum()),
           'actor': cfg.agent.actor.label,
           'coverage': coverage(obs[:, :2], task), 'phases': {},
           # ext's (the evaluated actor's) success at the last evaluation: did it exploit?
           'final_success': _final_success(run_dir)}
    names = lrn.names
    for label, code in _phases(cfg.agent.algorithm).items():
        sel = after_warmup & (np.ones(n, bool) if code is None else phase == code)
        row = {'steps': int(sel.sum()), 'coverage': coverage(obs[sel, :2], task),
               'late_new_cells': late_new_cells(obs[sel, :2], late[sel], task),
               'at_bound': float(at_bound[sel].mean()) if sel.any() else float('nan'),
               'near_wall': float(near_wall[sel].mean()) if sel.any() else float('nan'),
               # when the bang-bang sets in: the share at the bounds per TIME_WINDOW steps
               'at_bound_over_time': [
                   float(at_bound[w:w + TIME_WINDOW][sel[w:w + TIME_WINDOW]].mean())
                   if sel[w:w + TIME_WINDOW].any() else float('nan')
                   for w in range(0, n, TIME_WINDOW)]}
        agent = names.index(label) if label in names else 0
        # int learns from c (r + beta b) (c: int_reward_scale), its Q is measured against that
        r = reward if (names[agent] != 'int' or b is None) else \
            cfg.agent.int_reward_scale * (reward + cfg.agent.beta * b)
        ret, left = discounted_returns(r.astype(np.float64), ends, gamma)
        # Late steps whose return the episode's end barely cuts (a goal ends it exactly, but
        # is too rare here to count on).
        pick = sel & late & (left >= HORIZON_LEFT)
        if pick.any():
            q = _twin_q(lrn, agent, obs[pick], act[pick])
            gap = float(np.abs(q[0] - q[1]).mean())
            # On a reward that is ~always 0, Q = gamma (Q - E|Q1 - Q2| / 2) at clipped double
            # Q's fixed point: the bias the twin gap alone predicts.
            row.update(q=float(q.min(0).mean()), realised=float(ret[pick].mean()),
                       twin_gap=gap, q_points=int(pick.sum()),
                       twin_bias=-gamma / (1 - gamma) * gap / 2)
        late_sel = sel & late
        if late_sel.any():
            with torch.no_grad():
                pre = lrn.actors()[names[agent]].net(torch.as_tensor(obs[late_sel])).numpy()
            # The deterministic action at the bound in some dimension, and how deep into
            # tanh's flat part (|pre-activation| > SATURATION: gradient below 1%) the actor sits.
            signs = np.sign(pre).astype(int)
            _, counts = np.unique(signs, axis=0, return_counts=True)
            row.update(actor_at_bound=float((np.abs(np.tanh(pre)) > BOUND).any(1).mean()),
                       # A state-independent policy: the share of late states whose action
                       # points into the most common quadrant (0.25 for random directions).
                       actor_one_direction=float(counts.max() / len(signs)),
                       # tanh's slope at the median state's smallest |pre-activation|: how
                       # much of dQ/da still reaches the actor's weights.
                       actor_tanh_slope=float(np.median(1 - np.tanh(np.abs(pre).min(1)) ** 2)),
                       actor_saturated=float((np.abs(pre) > SATURATION).any(1).mean()),
                       actor_preactivation=float(np.median(np.abs(pre).max(1))),
                       # How much the deterministic action changes from state to state
                       # (mean over dimensions of its std over late states, x max_action):
                       # 0 for one constant action, 1 for bang-bang split evenly by state.
                       actor_spread=float(np.tanh(pre).std(0).mean()),
                       q_action_gradient=_q_action_gradient(lrn, agent, obs[late_sel],
                                                            act[late_sel]))
        out['phases'][label] = row
    if b is not None:
        # Does b pay for speed? (obs[2:4] is the ball's velocity after the step.)
        speed = np.linalg.norm(nxt[:, 2:4], axis=1)
        keep = after_warmup & np.isfinite(b)
        out['intrinsic_speed_corr'] = float(np.corrcoef(b[keep], speed[keep])[0, 1]) \
            if keep.sum() > 2 and b[keep].std() > 0 and speed[keep].std() > 0 else float('nan')
        out['intrinsic_near_wall'] = float(b[near_wall & after_warmup].mean())
        out['intrinsic_away'] = float(b[~near_wall & after_warmup].mean())
        out['intrinsic_mean'] = float(b.mean())
    arrays = {'xy': obs[:, :2], 'phase': phase, 'b': b, 'start': cfg.start_steps}
    return out, arrays


def phase_heatmaps(arrays, info, path, windows=4):
    """Rows: ext's steps, int's steps (dexr) or all (others); columns: windows of the run."""
    plt = pyplot()
    from matplotlib.colors import LogNorm
    task = info['task']
    _, rows, cols = maze_geometry(task)
    xy, phase, n = arrays['xy'], arrays['phase'], len(arrays['xy'])
    phases = _phases(info['algorithm'])
    edges = np.linspace(0, n, windows + 1).astype(int)
    fig, axes = plt.subplots(len(phases), windows, figsize=(2.6 * windows, 2.7 * len(phases)),
                             squeeze=False)
    for i, (label, code) in enumerate(phases.items()):
        for w in range(windows):
            ax = axes[i, w]
            idx = np.arange(edges[w], edges[w + 1])
            if code is not None:
                idx = idx[phase[idx] == code]
            if len(idx):
                ax.hist2d(xy[idx, 0], xy[idx, 1], bins=[cols * 8, rows * 8],
                          range=[[-cols / 2, cols / 2], [-rows / 2, rows / 2]], norm=LogNorm(),
                          cmap='viridis')
            draw_walls(ax, task)
            ax.set_title(f'{label}: steps {edges[w] // 1000}k-{edges[w + 1] // 1000}k '
                         f'({len(idx)})', fontsize=7)
    beta = '' if info['algorithm'] == 'td3' else f" {info['intrinsic']}/{info['target']} " \
        f"beta {info['beta']:g}"
    fig.suptitle(f"{info['algorithm']}{beta}, seed {info['seed']}: where each phase went",
                 fontsize=9)
    return save_figure(fig, path)


def intrinsic_map(arrays, info, path):
    """The final model's mean intrinsic reward per eighth cell over the stored transitions."""
    if arrays['b'] is None:
        return None
    plt = pyplot()
    from matplotlib.colors import LogNorm
    task = info['task']
    _, rows, cols = maze_geometry(task)
    xy, b = arrays['xy'], arrays['b']
    rng = [[-cols / 2, cols / 2], [-rows / 2, rows / 2]]
    bins = [cols * 8, rows * 8]
    s, _, _ = np.histogram2d(xy[:, 0], xy[:, 1], bins=bins, range=rng, weights=b)
    c, _, _ = np.histogram2d(xy[:, 0], xy[:, 1], bins=bins, range=rng)
    mean = np.where(c > 0, s / np.maximum(c, 1), np.nan)
    fig, ax = plt.subplots(figsize=(3.6, 3.4))
    im = ax.imshow(mean.T, origin='lower', extent=[*rng[0], *rng[1]], norm=LogNorm(),
                   cmap='magma')
    draw_walls(ax, task)
    fig.colorbar(im, ax=ax, shrink=0.8, label='b (final model)')
    ax.set_title(f"{info['intrinsic']}/{info['target']} beta {info['beta']:g} "
                 f"s{info['seed']}", fontsize=8)
    return save_figure(fig, path)


SUMMARY_COLUMNS = (
    ('coverage', lambda r: r['coverage'], 2),
    ('goal rewards', lambda r: r['goal_rewards'], 0),
    ('final success', lambda r: r.get('final_success', np.nan), 2),
    ('ext coverage', lambda r: r['phases'].get('ext', {}).get('coverage', np.nan), 2),
    ('explorer coverage', lambda r: r['phases'].get('int', r['phases'].get('all', {}))
     .get('coverage', np.nan), 2),
    ('explorer at bounds', lambda r: r['phases'].get('int', r['phases'].get('all', {}))
     .get('at_bound', np.nan), 2),
    ('explorer near a wall', lambda r: r['phases'].get('int', r['phases'].get('all', {}))
     .get('near_wall', np.nan), 2),
    ('explorer actor saturated', lambda r: r['phases'].get('int', r['phases'].get('all', {}))
     .get('actor_saturated', np.nan), 2),
    ('explorer max pre-tanh (median)', lambda r: r['phases'].get('int', r['phases'].get(
        'all', {})).get('actor_preactivation', np.nan), 1),
    ('explorer dQ/da (median)', lambda r: r['phases'].get('int', r['phases'].get(
        'all', {})).get('q_action_gradient', np.nan), 3),
    ('ext max pre-tanh (median)', lambda r: r['phases'].get('ext', {}).get(
        'actor_preactivation', np.nan), 1),
    ('ext dQ/da (median)', lambda r: r['phases'].get('ext', {}).get(
        'q_action_gradient', np.nan), 4),
    ('explorer one direction', lambda r: r['phases'].get('int', r['phases'].get('all', {}))
     .get('actor_one_direction', np.nan), 2),
    ('explorer tanh slope (median)', lambda r: r['phases'].get('int', r['phases'].get(
        'all', {})).get('actor_tanh_slope', np.nan), 4),
    ('explorer action spread', lambda r: r['phases'].get('int', r['phases'].get(
        'all', {})).get('actor_spread', np.nan), 2),
    ('explorer late new cells', lambda r: r['phases'].get('int', r['phases'].get(
        'all', {})).get('late_new_cells', np.nan), 3),
    ('corr(b, speed)', lambda r: r.get('intrinsic_speed_corr', np.nan), 2),
    ('b near walls / away', lambda r: r.get('intrinsic_near_wall', np.nan)
     / r.get('intrinsic_away', np.nan), 2),
    ('int Q / realised', lambda r: r['phases'].get('int', {}).get('q', np.nan)
     / r['phases'].get('int', {}).get('realised', np.nan), 2),
    ('ext Q', lambda r: r['phases'].get('ext', r['phases'].get('all', {})).get('q', np.nan),
     2),
    ('ext twin bias', lambda r: r['phases'].get('ext', r['phases'].get('all', {}))
     .get('twin_bias', np.nan), 2),
)


def summary_table(rows):
    """Markdown: one line per configuration, each column's mean over seeds [95% bootstrap
    interval]. The explorer is int for dexr, the one acting policy otherwise."""
    from .stats import bootstrap_ci, fmt_ci
    groups = {}
    for r in rows:
        key = (r['algorithm'], r['intrinsic'] or '-', r['target'] or '-', r['beta'],
               r.get('int_reward_scale', 1.0), r.get('actor') or '-', tuple(r['hidden']),
               r['steps'])
        groups.setdefault(key, []).append(r)
    head = ['algorithm', 'intrinsic', 'target', 'beta', 'int reward scale', 'actor update',
            'nets', 'steps', 'seeds',
            *(c[0] for c in SUMMARY_COLUMNS)]
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for (alg, model, target, beta, scale, actor, hidden, steps), rs in sorted(groups.items()):
        cells = [alg, model, target, f'{beta:g}', f'{scale:g}', actor,
                 'x'.join(map(str, hidden)), str(steps),
                 ' '.join(str(r['seed']) for r in sorted(rs, key=lambda r: r['seed']))]
        for _, get, digits in SUMMARY_COLUMNS:
            vals = [float(get(r)) for r in rs]
            vals = [v for v in vals if np.isfinite(v)]
            cells.append(fmt_ci(bootstrap_ci(vals), digits) if vals else '-')
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines) + '\n'


def config_label(r):
    if r['algorithm'] == 'td3':
        return 'td3'
    scale = r.get('int_reward_scale', 1.0)
    return (f"{r['algorithm']} {r['intrinsic']} beta {r['beta']:g}"
            + (f" (int x{scale:g})" if scale != 1 else '')
            + (f" {r['actor']}" if r.get('actor') else '')
            + (' delta' if r['target'] == 'delta' else ''))


def bounds_figure(rows, path):
    """The explorer's share of actions at the bounds over the run, per configuration (mean
    over seeds, each seed faint): when the bang-bang sets in."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    groups = {}
    for r in rows:
        groups.setdefault(config_label(r), []).append(r)
    for i, (label, rs) in enumerate(sorted(groups.items())):
        curves = [r['phases'].get('int', r['phases'].get('all', {})).get('at_bound_over_time')
                  for r in rs]
        curves = [np.array(c) for c in curves if c]
        if not curves:
            continue
        n = min(len(c) for c in curves)
        x = (np.arange(n) + 0.5) * TIME_WINDOW / 1000
        colour = f'C{i % 10}'
        for c in curves:
            ax.plot(x, c[:n], color=colour, alpha=0.25, lw=0.8)
        ax.plot(x, np.nanmean([c[:n] for c in curves], axis=0), color=colour, lw=2,
                label=f'{label} ({len(curves)} seeds)')
    ax.set_xlabel('env steps (k)')
    ax.set_ylabel("explorer's actions at a bound")
    ax.set_ylim(0, 1)
    ax.legend(fontsize=7, loc='lower right')
    return save_figure(fig, path)


def main(argv=None):
    p = argparse.ArgumentParser(prog='python -m dexr_ros.reporting.maze_diagnosis',
                                description=__doc__.split('\n\n')[0])
    p.add_argument('runs', nargs='*', help='finished PointMaze run directories')
    p.add_argument('--out', help='folder for diagnosis.json and the figures')
    p.add_argument('--windows', type=int, default=4)
    p.add_argument('--table', metavar='DIAGNOSIS_JSON',
                   help="print the summary table of a kept diagnosis.json (the page's table; "
                        'no run directories needed)')
    args = p.parse_args(argv)
    if args.table:
        print(summary_table(json.loads(Path(args.table).read_text())), end='')
        return 0
    if not args.runs or not args.out:
        p.error('give run directories and --out (or --table DIAGNOSIS_JSON)')
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for run in args.runs:
        info, arrays = diagnose(run)
        # Named by configuration: runs of different grids share directory names.
        name = re.sub(r'[^A-Za-z0-9.]+', '-', config_label(info)).strip('-') + f"-s{info['seed']}"
        phase_heatmaps(arrays, info, out / f'phases_{name}.png', args.windows)
        intrinsic_map(arrays, info, out / f'intrinsic_{name}.png')
        rows.append(info)
        print(json.dumps(info))
    (out / 'diagnosis.json').write_text(json.dumps(rows, indent=1))
    bounds_figure(rows, out / 'bounds_over_time.png')
    (out / 'diagnosis.md').write_text(summary_table(rows))
    print(summary_table(rows))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
