"""Figures and tables from run directories (the experiments' aggregate step), as PNG + Markdown.

Each figure mirrors one of the paper's: learning curves (Fig. 3/5/8), PointMaze visitation of
the collected data (Fig. 4a), exploitation rollouts over the maze (Fig. 7), Q estimate vs the
observed return and the Bellman error (Fig. 9), sensitivity to the truncation schedule (Fig. 10)
and final score against beta.
"""
from collections import defaultdict
from pathlib import Path

import numpy as np

from ..core.config import is_maze
from .plotting import COLORS, legend, pyplot, save_figure
from .remedy_cost import by_actor_update as actor_update_groups
from .runs import coverage_of, load_runs, maze_geometry, schedule_label
def _band(ax, runs, key, label, color, style='-'):
    """Mean and +-1 std over seeds of one metric against env steps."""
    curves = [(r.evals['env_steps'], r.evals[key]) for r in runs if key in r.evals]
    if not curves:
        return
    n = min(len(c[0]) for c in curves)
    x = curves[0][0][:n]
    ys = np.stack([c[1][:n] for c in curves])
    mean, sd = np.nanmean(ys, 0), np.nanstd(ys, 0)
    ax.plot(x, mean, style, color=color, label=f'{label} (n={len(curves)})')
    ax.fill_between(x, mean - sd, mean + sd, color=color, alpha=0.15)


def _main_runs(runs, include_ros=False):
    """Runs on the task's default truncation schedule (not part of a truncation sweep); runs
    through the ROS graph only where asked (they are compared, never pooled with the rest)."""
    by_task = defaultdict(list)
    for r in runs:
        if include_ros or not r.via_ros:
            by_task[r.task].append(r)
    out = []
    for task, group in by_task.items():
        dexr_truncs = [r.truncation for r in group if r.algorithm == 'dexr']
        common = max(set(dexr_truncs), key=dexr_truncs.count) if dexr_truncs else None
        out += [r for r in group if r.algorithm != 'dexr' or r.truncation == common]
    return out


def learning_curves(runs, out):
    """One figure per beta level: a panel per task, a line per algorithm (Fig. 3 / 5 / 8)."""
    plt = pyplot()
    runs = _main_runs(runs, include_ros=True)
    tasks = sorted({r.task for r in runs})
    betas = sorted({r.beta for r in runs if r.algorithm != 'td3'}) or [0.0]
    paths = []
    for beta in betas:
        # Only the tasks this beta was run on (td3 has no beta and joins every panel).
        shown = [t for t in tasks if any(r.task == t and r.beta == beta and r.algorithm != 'td3'
                                         for r in runs)] or tasks
        fig, axes = plt.subplots(1, len(shown), figsize=(4.2 * len(shown), 3.6), squeeze=False)
        for ax, task in zip(axes[0], shown):
            groups = defaultdict(list)
            for r in runs:
                if r.task == task and (r.algorithm == 'td3' or r.beta == beta):
                    groups[(r.algorithm, r.label)].append(r)
            for (alg, label), group in sorted(groups.items()):
                _band(ax, group, group[0].score_key(), label, COLORS.get(alg, 'k'),
                      '--' if group[0].via_ros else '-')
            maze = is_maze(task)
            ax.set(title=task, xlabel='env steps',
                   ylabel='evaluation success rate' if maze else 'evaluation return')
            if maze:
                ax.set_ylim(-0.05, 1.05)
            ax.grid(alpha=0.3)
            legend(ax, fontsize=7)
        fig.suptitle(f'Deterministic exploitation policy, beta = {beta:g} (mean +- sd over seeds)')
        paths.append(save_figure(fig, out / f'learning_curves_beta{beta:g}.png'))
    return paths


def draw_walls(ax, task):
    grid, rows, cols = maze_geometry(task)
    import matplotlib.patches as patches
    for i, row in enumerate(grid):
        for j, cell in enumerate(row):
            x, y = j - cols / 2, rows / 2 - i - 1       # gymnasium-robotics cell centres +- 0.5
            if cell == 1:
                ax.add_patch(patches.Rectangle((x, y), 1, 1, color='0.25'))
            elif cell in ('r', 'g'):
                ax.plot(x + 0.5, y + 0.5, 'o', color='lime' if cell == 'r' else 'red', ms=9,
                        mec='k')
    ax.set_xlim(-cols / 2, cols / 2)
    ax.set_ylim(-rows / 2, rows / 2)
    ax.set_aspect('equal')
    ax.set_xticks([])
    ax.set_yticks([])


def by_actor_update(runs):
    """[(file suffix, title note, runs)] per actor update (remedy_cost.by_actor_update's
    groups: the paper's first, then each remedy of issue 46), never mixed in a figure."""
    return [('' if not a else f'_{a}', '' if not a else f'\nactor update {a}', group)
            for a, group in actor_update_groups(runs)]


def visitation_heatmaps(runs, out):
    """Where each algorithm's collected data went, per PointMaze layout and actor update
    (Fig. 4a)."""
    return [p for suffix, note, group in by_actor_update(_main_runs(runs))
            for p in _visitation(group, out, suffix, note)]


def _visitation(runs, out, suffix, note):
    plt = pyplot()
    from matplotlib.colors import LogNorm
    paths = []
    for task in sorted({r.task for r in runs if r.is_maze}):
        picks = []
        for alg in ('dexr', 'td3', 'derl', 'exp', 'eipo'):
            cands = [r for r in runs if r.task == task and r.algorithm == alg
                     and (r.path / 'visits.npz').is_file()]
            if cands:
                beta = max(r.beta for r in cands)
                picks.append(min((r for r in cands if r.beta == beta), key=lambda r: r.seed))
        if not picks:
            continue
        _, rows, cols = maze_geometry(task)
        fig, axes = plt.subplots(1, len(picks), figsize=(max(3.4 * len(picks), 7.0), 3.6),
                                 squeeze=False)
        for ax, r in zip(axes[0], picks):
            xy = np.load(r.path / 'visits.npz')['xy']
            h = ax.hist2d(xy[:, 0], xy[:, 1], bins=[cols * 8, rows * 8],
                          range=[[-cols / 2, cols / 2], [-rows / 2, rows / 2]], norm=LogNorm(),
                          cmap='viridis')
            draw_walls(ax, task)
            beta = '' if r.algorithm == 'td3' else f', beta {r.beta:g}'
            ax.set_title(f'{r.algorithm}{beta}: {len(xy)} steps', fontsize=9)
        fig.colorbar(h[3], ax=axes[0].tolist(), label='visits (log)', shrink=0.8)
        fig.suptitle(f'{task}: state visitation of the collected data (seed {picks[0].seed})'
                     f'{note}')
        paths.append(save_figure(fig, out / f'visitation_{task}{suffix}.png', layout=False))
    return paths


def _rollout_paths(run, episodes=3):
    """Deterministic rollouts of a run's evaluated actor, from its checkpoint."""
    import torch

    from ..core.algorithms import make_learner
    from ..core.config import RunConfig, from_dict
    from ..core.tasks import make_task
    from ..records.checkpoints import load_checkpoint
    ckpt = load_checkpoint(run.path / 'checkpoint.pt')
    cfg = from_dict(RunConfig, ckpt['config'])
    env = make_task(cfg.task)
    high = env.action_space.high.astype(np.float32)
    learner = make_learner(env.observation_space.shape[0], env.action_space.shape[0], high,
                           cfg.agent)
    learner.load_state_dict(ckpt['learner'])
    actor = learner.actors()[learner.spec.evaluated]
    paths = []
    for i in range(episodes):
        obs, _ = env.reset(seed=20_000 + i)
        xy, done = [obs[:2].copy()], False
        while not done:
            with torch.no_grad():
                action = actor(torch.as_tensor(obs).unsqueeze(0))[0].numpy()
            obs, _, term, trunc, _ = env.step(action)
            xy.append(obs[:2].copy())
            done = term or trunc
        paths.append((np.asarray(xy), bool(term)))
    return paths


def exploitation_rollouts(runs, out):
    """The exploitation policy drawn over the maze, a row per beta, per actor update (Fig. 7;
    Fig. 4b's exploitation trajectories)."""
    return [p for suffix, note, group in by_actor_update(_main_runs(runs))
            for p in _rollouts(group, out, suffix, note)]


def _rollouts(runs, out, suffix, note):
    plt = pyplot()
    paths = []
    for task in sorted({r.task for r in runs if r.is_maze}):
        betas = sorted({r.beta for r in runs if r.task == task and r.algorithm != 'td3'}) or [0]
        algs = [a for a in ('dexr', 'derl', 'exp', 'td3')
                if any(r.task == task and r.algorithm == a for r in runs)]
        if not algs:            # e.g. a grid of EIPO alone: no TD3-family actor to roll out
            continue
        fig, axes = plt.subplots(len(betas), len(algs), figsize=(max(3.2 * len(algs), 7.0),
                                                                 3.3 * len(betas)),
                                 squeeze=False)
        for bi, beta in enumerate(betas):
            for ai, alg in enumerate(algs):
                ax = axes[bi][ai]
                cands = [r for r in runs if r.task == task and r.algorithm == alg
                         and (alg == 'td3' or r.beta == beta)
                         and (r.path / 'checkpoint.pt').is_file()]
                draw_walls(ax, task)
                if not cands:
                    continue
                r = min(cands, key=lambda r: r.seed)
                for xy, reached in _rollout_paths(r):
                    ax.plot(xy[:, 0], xy[:, 1], '-', lw=1.2, color=COLORS.get(alg, 'k'),
                            alpha=0.9 if reached else 0.5)
                ax.set_title(f'{alg}' + ('' if alg == 'td3' else f', beta {beta:g}'), fontsize=9)
        fig.suptitle(f'{task}: deterministic exploitation rollouts at the end of training'
                     f'{note}')
        paths.append(save_figure(fig, out / f'rollouts_{task}{suffix}.png'))
    return paths


def q_and_bellman(runs, out):
    """Q(s0, pi(s0)) against the observed discounted return, and the critic loss (Fig. 9)."""
    plt = pyplot()
    runs = _main_runs(runs)
    paths = []
    for task in sorted({r.task for r in runs}):
        group = [r for r in runs if r.task == task]
        beta = max([r.beta for r in group if r.algorithm != 'td3'] or [0.0])
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
        for alg in ('dexr', 'derl', 'exp', 'eipo', 'td3'):
            sel = [r for r in group if r.algorithm == alg and (alg == 'td3' or r.beta == beta)]
            if not sel:
                continue
            color = COLORS[alg]
            _band(axes[0], sel, 'q_estimate', f'{alg}: Q estimate', color, '-')
            _band(axes[0], sel, 'discounted_return', f'{alg}: observed', color, ':')
            agent = 'int' if alg == 'exp' else 'ext'
            key = f'{agent}/critic_loss'
            losses = [(r.train['env_steps'], r.train[key]) for r in sel if key in r.train]
            if losses:
                n = min(len(x) for x, _ in losses)
                ys = np.stack([y[:n] for _, y in losses])
                axes[1].plot(losses[0][0][:n], ys.mean(0), color=color, label=alg)
        axes[0].set(xlabel='env steps', ylabel='discounted value at s0',
                    title='Q estimate (solid) vs observed discounted return (dotted)')
        axes[1].set(xlabel='env steps', ylabel='critic loss (Bellman error)', yscale='log',
                    title='Bellman error of the evaluated agent')
        for ax in axes:
            ax.grid(alpha=0.3)
            legend(ax, fontsize=7)
        fig.suptitle(f'{task}, beta = {beta:g}')
        paths.append(save_figure(fig, out / f'q_bellman_{task}.png'))
    return paths


def truncation_sensitivity(runs, out):
    """Final score of dexr per truncation schedule, with exp at the same beta (Fig. 10)."""
    plt = pyplot()
    paths = []
    for task in sorted({r.task for r in runs}):
        dexr = [r for r in runs if r.task == task and r.algorithm == 'dexr' and not r.via_ros]
        schedules = sorted({r.truncation for r in dexr})
        if len(schedules) < 2:
            continue
        betas = sorted({r.beta for r in dexr})
        fig, ax = plt.subplots(figsize=(1.6 + 1.3 * len(schedules), 3.8))
        width = 0.8 / len(betas)
        for bi, beta in enumerate(betas):
            means, sds = [], []
            for sch in schedules:
                vals = [r.final_score() for r in dexr if r.truncation == sch and r.beta == beta]
                means.append(np.nanmean(vals))
                sds.append(np.nanstd(vals))
            xs = np.arange(len(schedules)) + bi * width
            ax.bar(xs, means, width, yerr=sds, label=f'dexr, beta {beta:g}', alpha=0.8)
            exp = [r.final_score() for r in runs if r.task == task and r.algorithm == 'exp'
                   and r.beta == beta and not r.via_ros]
            if exp:
                ax.axhline(np.nanmean(exp), ls='--', color=f'C{bi}', lw=1,
                           label=f'exp, beta {beta:g}')
        ax.set_xticks(np.arange(len(schedules)) + width * (len(betas) - 1) / 2)
        ax.set_xticklabels([schedule_label(s).replace(' ', '\n', 1) for s in schedules],
                           fontsize=7)
        maze = is_maze(task)
        ax.set(ylabel='final success rate' if maze else 'final return',
               title=f'{task}: DEXR vs truncation schedule')
        legend(ax, fontsize=7)
        ax.grid(alpha=0.3, axis='y')
        paths.append(save_figure(fig, out / f'truncation_{task}.png'))
    return paths


def beta_sensitivity(runs, out):
    """Final score against beta, a line per algorithm, a panel per task."""
    plt = pyplot()
    runs = _main_runs(runs)
    tasks = sorted({r.task for r in runs})
    fig, axes = plt.subplots(1, len(tasks), figsize=(4 * len(tasks), 3.4), squeeze=False)
    for ax, task in zip(axes[0], tasks):
        group = [r for r in runs if r.task == task]
        betas = sorted({r.beta for r in group if r.algorithm != 'td3'})
        for alg in ('dexr', 'derl', 'exp', 'eipo'):
            pts = [(b, [r.final_score() for r in group if r.algorithm == alg and r.beta == b])
                   for b in betas]
            pts = [(b, v) for b, v in pts if v]
            if pts:
                bs = [b for b, _ in pts]
                ax.errorbar(bs, [np.nanmean(v) for _, v in pts],
                            yerr=[np.nanstd(v) for _, v in pts], marker='o', capsize=3,
                            color=COLORS[alg], label=alg)
        td3 = [r.final_score() for r in group if r.algorithm == 'td3']
        if td3:
            ax.axhline(np.nanmean(td3), color=COLORS['td3'], ls='--', label='td3')
        if betas and min(betas) > 0:
            ax.set_xscale('log')
        maze = is_maze(task)
        ax.set(title=task, xlabel='beta', ylabel='final success rate' if maze else 'final return')
        ax.grid(alpha=0.3)
        legend(ax, fontsize=7)
    fig.suptitle('Sensitivity to the intrinsic reward scale (mean +- sd over seeds)')
    return [save_figure(fig, out / 'beta_sensitivity.png')]


def final_table(runs, out):
    """Markdown table of final scores, mean +- std over seeds, per task and variant."""
    rows = defaultdict(list)
    for r in runs:
        trunc = '' if r.algorithm != 'dexr' else ' ' + schedule_label(r.truncation)
        name = r.label + ('' if r.algorithm == 'td3' else f', beta {r.beta:g}') + trunc
        steps = int(r.evals['env_steps'].max()) if 'env_steps' in r.evals else 0
        rows[(r.task, name)].append((r.final_score(), r.mean_score(), steps))
    lines = ['| task | algorithm | env steps | final score | mean over evaluations | seeds |',
             '|---|---|---|---|---|---|']
    for (task, name), vals in sorted(rows.items()):
        final, mean = (np.asarray([v[i] for v in vals], float) for i in (0, 1))
        lines.append(f'| {task} | {name} | {vals[0][2]} | {np.nanmean(final):.3f} +- '
                     f'{np.nanstd(final):.3f} | {np.nanmean(mean):.3f} +- {np.nanstd(mean):.3f} '
                     f'| {len(vals)} |')
    path = out / 'final_scores.md'
    path.write_text('\n'.join(lines) + '\n')
    return [path]


def coverage_table(runs, out):
    """PointMaze exploration: share of the free maze visited, and goal hits while collecting."""
    lines = ['| task | algorithm | free area visited | collection episodes reaching the goal |',
             '|---|---|---|---|']
    any_rows = False
    for r in sorted(_main_runs(runs), key=lambda r: (r.task, r.algorithm, r.beta, r.seed)):
        c = coverage_of(r) if r.is_maze else None
        if c is None:
            continue
        share, hits, n = c
        beta = '' if r.algorithm == 'td3' else f', beta {r.beta:g}'
        lines.append(f'| {r.task} | {r.algorithm}{beta} (seed {r.seed}) | {share:.0%} | '
                     f'{hits} of {n} |')
        any_rows = True
    if not any_rows:
        return []
    path = out / 'coverage.md'
    path.write_text('\n'.join(lines) + '\n')
    return [path]


def make_all(root, out=None):
    root = Path(root)
    out = Path(out) if out else root / 'figures'
    out.mkdir(parents=True, exist_ok=True)
    runs = load_runs(root)
    if not runs:
        raise SystemExit(f'no finished runs (summary.json) under {root}')
    paths = []
    for fn in (learning_curves, visitation_heatmaps, exploitation_rollouts, q_and_bellman,
               truncation_sensitivity, beta_sensitivity, final_table, coverage_table):
        paths += fn(runs, out)
    return paths
