"""Fig. 9 as the paper draws it (issue 47): DeRL's exploitation critic against DEXR's, by the
size of the Q error and by the Bellman error over training; Exp beside them.

The paper: "DeRL heavily overestimates its current performance in its Q-estimation ... DeRL
suffers from very high Bellman errors ... While DEXR accurately estimates the Q-value and enjoys
smooth Bellman error."

Q error: at each evaluation, Q(s0, pi(s0)) (min of the twin critics, the exploitation actor's;
Exp's one critic carries beta times the bonus in its target) minus the discounted return the
same evaluation episodes then realised (evaluations.csv: q_estimate, discounted_return).
Bellman error: train.csv's critic_loss is, per 1000-update window, the mean over updates of
MSE(Q1, y) + MSE(Q2, y), so sqrt(critic_loss / 2) is the window's RMS Bellman error.
Both are divided by the setting's scale S, the largest mean size abs(G) of the realised
discounted return of any cell of the setting (a size: HalfCheetah's returns are negative in
many cells, and its signed mean is near 0), so that tasks compare. Locomotion only: a maze's
realised return is 0 on most evaluations and has no scale to divide by.
"""
from collections import defaultdict

import numpy as np

from .claims import explained, paired_by_seed
from .plotting import COLORS, pyplot, save_figure
from .scales import plain, setting
from .stats import ONE_SEED, bootstrap_ci, fmt_ci, one_value

ALGORITHMS = ('dexr', 'derl', 'exp')
# "accurately estimates": DEXR's signed error within 10% of the scale S.
ACCURACY_SHARE = 0.1


def critic_column(run):
    """The train.csv column of the critic whose Q the evaluations report: the exploitation
    critic (ext) where there is one, Exp's single critic (int) otherwise."""
    return 'ext/critic_loss' if 'ext/critic_loss' in run.train else 'int/critic_loss'


def q_scale(runs, like):
    """(S, cell label): the largest mean over seeds of a run's mean abs(G) (G: the realised
    discounted return of its evaluations), over the cells of `like`'s setting."""
    cells = defaultdict(list)
    for r in runs:
        if plain(r) and setting(r) == setting(like) and 'discounted_return' in r.evals:
            name = r.algorithm if r.algorithm in ('td3', 'sb3_td3') else \
                f'{r.algorithm}, beta {r.beta:g}'
            cells[name + r.suffix].append(float(np.nanmean(np.abs(r.evals['discounted_return']))))
    means = [(float(np.nanmean(v)), name) for name, v in sorted(cells.items())]
    return max(means) if means else (float('nan'), '')


def q_error(run, scale, signed=False):
    """The run's mean over evaluations of (Q - G) / S, or of |Q - G| / S."""
    gap = run.evals['q_estimate'] - run.evals['discounted_return']
    return float(np.nanmean(gap if signed else np.abs(gap)) / scale)


def bellman_error(run, scale):
    """(mean over the training log, peak) of the RMS Bellman error / S; NaN without a log."""
    loss = run.train.get(critic_column(run))
    if loss is None or not np.isfinite(loss).any():
        return float('nan'), float('nan')
    rms = np.sqrt(loss[np.isfinite(loss)] / 2) / scale
    return float(rms.mean()), float(rms.max())


def _pooled(rs, betas, score):
    """Mean over betas per seed (seeds with every beta), bootstrapped over seeds: (ci, seeds)."""
    table = paired_by_seed(rs, betas, score)
    return bootstrap_ci([np.mean(v) for v in table.values()]), len(table)


def _groups(runs):
    runs = [r for r in runs if r.algorithm in ALGORITHMS + ('td3',) and plain(r)
            and 'q_estimate' in r.evals and not r.is_maze]
    out = defaultdict(list)
    for r in runs:
        out[setting(r)].append(r)
    return sorted(out.items())


def q_accuracy(runs):
    """(markdown, claim rows) of Fig. 9 per setting: the size and sign of the Q error and the
    Bellman error, per algorithm, mean over betas per seed, bootstrapped over seeds."""
    lines, claims = [], []
    for name, group in _groups(runs):
        scale, scale_cell = q_scale(runs, group[0])
        learners = [r for r in group if r.algorithm in ALGORITHMS]
        betas = sorted({r.beta for r in learners})
        if not learners or not (np.isfinite(scale) and scale > 0):
            continue
        lines += [f'### {name}: Q error and Bellman error (Fig. 9)', '',
                  f'S = {scale:.1f}, the largest mean abs(G) of any cell ({scale_cell}), G '
                  'the discounted return realised by the evaluation episodes; every column is '
                  "divided by it. Q - G: Q(s0, pi(s0)) minus G, mean over the run's "
                  'evaluations; Bellman error: sqrt(critic_loss / 2), the RMS TD error of the '
                  'twin critics per 1000-update window of train.csv (Exp: its one critic, whose '
                  'target carries beta times the bonus). Mean over betas '
                  f'{", ".join(f"{b:g}" for b in betas)} per seed.', '',
                  '| algorithm | seeds | ' + ' | '.join(f'abs(Q - G) / S, beta {b:g}'
                                                      for b in betas)
                  + ' | abs(Q - G) / S | (Q - G) / S | Bellman error / S, mean over training '
                  '| Bellman error / S, peak |', '|---|---|' + '---|' * (len(betas) + 4)]
        size, sign, bell, peak, seeds = {}, {}, {}, {}, {}
        for alg in ALGORITHMS:
            rs = [r for r in group if r.algorithm == alg]
            if not rs:
                continue
            size[alg], seeds[alg] = _pooled(rs, betas, lambda r: q_error(r, scale))
            if not seeds[alg]:
                continue
            sign[alg], _ = _pooled(rs, betas, lambda r: q_error(r, scale, signed=True))
            bell[alg], _ = _pooled(rs, betas, lambda r: bellman_error(r, scale)[0])
            peak[alg], _ = _pooled(rs, betas, lambda r: bellman_error(r, scale)[1])
            per_beta = [fmt_ci(bootstrap_ci([q_error(r, scale) for r in rs if r.beta == b]), 2)
                        for b in betas]
            lines.append(f'| {alg} | {seeds[alg]} | ' + ' | '.join(per_beta) + ' | '
                         + ' | '.join(fmt_ci(c, 2) for c in (size[alg], sign[alg], bell[alg],
                                                             peak[alg])) + ' |')
        td3 = [r for r in group if r.algorithm == 'td3']
        if td3:       # plain TD3 has no beta: one cell, no per-beta columns
            cis = [bootstrap_ci([f(r) for r in td3]) for f in (
                lambda r: q_error(r, scale), lambda r: q_error(r, scale, signed=True),
                lambda r: bellman_error(r, scale)[0], lambda r: bellman_error(r, scale)[1])]
            lines.append(f'| td3 (no beta) | {len(td3)} | ' + ' | '.join(['-'] * len(betas))
                         + ' | ' + ' | '.join(fmt_ci(c, 2) for c in cis) + ' |')
        lines.append('')
        if seeds.get('dexr') and seeds.get('derl'):
            claims += _rows(name, betas, scale, scale_cell, seeds, size, sign, bell, peak)
    return '\n'.join(lines), claims


def _rows(name, betas, scale, scale_cell, seeds, size, sign, bell, peak):
    n = f'n = {seeds["dexr"]}, {seeds["derl"]} seeds'
    over = f'mean over evaluations and betas {", ".join(f"{b:g}" for b in betas)}'
    scaled = f'S = {scale:.1f} ({scale_cell})'
    exp = (f'; exp beside: {fmt_ci(size["exp"], 2)}' if seeds.get('exp') else '')
    rows = []
    # Fig. 9 left, by size: DEXR's error below DeRL's.
    verdict = explained(size['dexr'], {'derl': size['derl']}, higher_is_better=False,
                         what="'s error")
    rows.append(('q_size', f"| DEXR's Q error is smaller than DeRL's ({name}) | Fig. 9 (left) | "
                           f'abs(Q(s0, pi(s0)) - G) / S, {over}: dexr {fmt_ci(size["dexr"], 2)}, '
                           f'derl {fmt_ci(size["derl"], 2)}{exp} ({n}; {scaled}) | {verdict} |'))
    # Fig. 9 left, by sign: DeRL over-estimates (its signed error above 0).
    m, lo, hi = sign['derl']
    verdict = (f'not shown: {ONE_SEED}' if one_value(sign['derl']) else
               'yes: its interval lies above 0' if lo > 0 else
               'no: its interval lies below 0 (it under-estimates)' if hi < 0 else
               'not shown: its interval includes 0')
    rows.append(('q_derl_over', f'| DeRL over-estimates its Q ({name}) | Fig. 9 (left) | '
                                f'(Q - G) / S of derl, {over}: {fmt_ci(sign["derl"], 2)} '
                                f'(n = {seeds["derl"]} seeds; {scaled}) | {verdict} |'))
    # Fig. 9 left: DEXR estimates accurately, its signed error within +-ACCURACY_SHARE of S.
    m, lo, hi = sign['dexr']
    said = f'the error {fmt_ci(sign["dexr"], 2)} '
    bound = f'+-{ACCURACY_SHARE:.2f}'
    verdict = (f'not shown: {ONE_SEED}' if one_value(sign['dexr']) else
               f'yes: {said}lies inside {bound}' if -ACCURACY_SHARE <= lo and hi <= ACCURACY_SHARE
               else f'no: {said}lies beyond {bound}' if lo > ACCURACY_SHARE
               or hi < -ACCURACY_SHARE else f'not shown: {said}reaches beyond {bound}')
    rows.append(('q_dexr_accurate', f'| DEXR estimates its Q accurately: (Q - G) / S within '
                                    f'+-{ACCURACY_SHARE:g} ({name}) | Fig. 9 (left) | (Q - G) / S '
                                    f'of dexr, {over}: {fmt_ci(sign["dexr"], 2)} (n = '
                                    f'{seeds["dexr"]} seeds; {scaled}; margin '
                                    f'+-{ACCURACY_SHARE:g} of S) | {verdict} |'))
    # Fig. 9 right: DeRL's Bellman error above DEXR's, over training.
    if np.isfinite(bell['dexr'][0]) and np.isfinite(bell['derl'][0]):
        verdict = explained(bell['dexr'], {'derl': bell['derl']}, higher_is_better=False,
                             what="'s Bellman error")
        rows.append(('bellman', f"| DeRL's Bellman error is higher than DEXR's ({name}) | "
                                f'Fig. 9 (right) | RMS Bellman error of the exploitation critic '
                                f'/ S, mean over the training log and betas: dexr '
                                f'{fmt_ci(bell["dexr"], 3)}, derl {fmt_ci(bell["derl"], 3)} '
                                f'(peak: dexr {fmt_ci(peak["dexr"], 3)}, derl '
                                f'{fmt_ci(peak["derl"], 3)}; {n}; {scaled}) | {verdict} |'))
    return rows


def _curve(rs, values):
    """(points, (mean, low, high) per point) over seeds of a per-run curve, each seed's curve
    the mean over its betas; runs cut to the shortest."""
    curves = [(r.seed, values(r)) for r in rs]
    n = min(len(c) for _, c in curves)
    if n == 0:
        return 0, None
    by_seed = defaultdict(list)
    for seed, c in curves:
        by_seed[seed].append(c[:n])
    ys = np.array([np.mean(v, axis=0) for _, v in sorted(by_seed.items())])
    return n, np.array([bootstrap_ci(ys[:, j]) for j in range(n)])


def q_figure(runs, path):
    """Fig. 9: per setting, abs(Q - G) / S at each evaluation (top) and the RMS Bellman error / S
    per training window (bottom), dexr, derl and exp, mean and 95% bootstrap band over seeds
    (each seed the mean over its betas); log scale, Exp's being far larger."""
    panels = [(name, group) for name, group in _groups(runs)
              if {'dexr', 'derl'} <= {r.algorithm for r in group}]
    if not panels:
        return None
    plt = pyplot()
    fig, axes = plt.subplots(2, len(panels), figsize=(4.2 * len(panels), 6.4), squeeze=False)
    for col, (name, group) in enumerate(panels):
        scale, _ = q_scale(runs, group[0])
        top, bottom = axes[0, col], axes[1, col]
        for alg in ALGORITHMS:
            rs = [r for r in group if r.algorithm == alg]
            if not rs:
                continue
            n, cis = _curve(rs, lambda r: np.abs(
                r.evals['q_estimate'] - r.evals['discounted_return']) / scale)
            if n:
                x = rs[0].evals['env_steps'][:n]
                top.plot(x, cis[:, 0], color=COLORS[alg], label=alg)
                top.fill_between(x, cis[:, 1], cis[:, 2], color=COLORS[alg], alpha=0.2)
            column = critic_column(rs[0])
            if all(column in r.train for r in rs):
                n, cis = _curve(rs, lambda r: np.sqrt(r.train[column] / 2) / scale)
                if n:
                    x = rs[0].train['env_steps'][:n]
                    bottom.plot(x, cis[:, 0], color=COLORS[alg], label=alg)
                    bottom.fill_between(x, cis[:, 1], cis[:, 2], color=COLORS[alg], alpha=0.2)
        task, rest = name.split(', ', 1)
        top.set(title=f'{task}\n{rest}', ylabel='abs(Q - G) / S', yscale='log')
        bottom.set(xlabel='env steps', ylabel='Bellman error / S', yscale='log')
        for ax in (top, bottom):
            ax.title.set_fontsize(9)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    fig.suptitle('Q error (top) and Bellman error (bottom) over training, divided by the '
                 "setting's scale S (mean, 95% bootstrap band over seeds)")
    return save_figure(fig, path)

