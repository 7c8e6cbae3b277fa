"""DEXR's robustness to beta, tested on DEXR's own return, and Sec. 5.1's comparison with the
better of Exp and TD3 (issue 47).

The paper (Sec. 5.1, Fig. 5): "DEXR performs favourable or comparable compared to Exp or TD3
(whichever performs better). And as we increase the exploration factor ... DEXR shows much
more robust performance compared to DeRL and Exp." Three claims, each with its own rule:

- beta_keeps: DEXR keeps its return. Its own drop in final score from the smallest to the
  largest beta, paired by seed, is at most the setting's margin (scales.margin_for): "yes"
  where the drop's interval lies at or below +margin, "no" where it lies wholly above it,
  "not shown" otherwise. One-sided: a gain at the larger beta keeps the return too.
- beta_less: DEXR loses less than Exp (DeRL): DEXR's drop interval below the other's ("yes"),
  above it ("no"), overlapping ("not shown").
- td3_or_exp: at the smallest beta, DEXR's final return minus that of the better (by mean) of
  Exp at that beta and TD3 is above -margin: "yes" where the difference's interval lies at or
  above -margin, "no" where it lies wholly below it. Different algorithms share no seed, so
  the difference is bootstrapped over each cell's seeds independently.
"""
from collections import defaultdict

import numpy as np

from .claims import explained, paired_by_seed
from .scales import margin_for, plain, setting
from .stats import ONE_SEED, Interval, bootstrap_ci, fmt_ci, one_value

ALGORITHMS = ('dexr', 'exp', 'derl')


def unpaired_difference(a, b, n=10_000, level=0.95, seed=0):
    """(mean, low, high) of mean(a) - mean(b), each resampled over its own values."""
    a = np.asarray([x for x in a if np.isfinite(x)], np.float64)
    b = np.asarray([x for x in b if np.isfinite(x)], np.float64)
    if not (a.size and b.size):
        return Interval(float('nan'), float('nan'), float('nan'), 0)
    rng = np.random.default_rng(seed)
    diffs = (a[rng.integers(0, a.size, (n, a.size))].mean(1)
             - b[rng.integers(0, b.size, (n, b.size))].mean(1))
    lo, hi = np.quantile(diffs, [(1 - level) / 2, (1 + level) / 2])
    return Interval(float(a.mean() - b.mean()), float(lo), float(hi), min(a.size, b.size))


def at_most(ci, bound, digits, what='the drop'):
    """'yes' / 'no' / 'not shown' for "ci is at most bound", with the numbers."""
    m, lo, hi = ci
    if not (np.isfinite(m) and np.isfinite(bound)):
        return 'not shown: no scores or no margin'
    said = f'{what} {fmt_ci(ci, digits)}'
    if one_value(ci):
        return f'not shown: {said}: {ONE_SEED}'
    if hi <= bound:
        return f'yes: {said} lies at or below +{bound:.{digits}f}'
    if lo > bound:
        return f'no: {said} lies above +{bound:.{digits}f}'
    return f'not shown: {said} reaches above +{bound:.{digits}f}'


def at_least(ci, bound, digits, what='the difference'):
    """'yes' / 'no' / 'not shown' for "ci is at least bound" (bound: -margin)."""
    m, lo, hi = ci
    if not (np.isfinite(m) and np.isfinite(bound)):
        return 'not shown: no scores or no margin'
    said = f'{what} {fmt_ci(ci, digits)}'
    if one_value(ci):
        return f'not shown: {said}: {ONE_SEED}'
    if lo >= bound:
        return f'yes: {said} lies at or above {bound:.{digits}f}'
    if hi < bound:
        return f'no: {said} lies below {bound:.{digits}f}'
    return f'not shown: {said} reaches below {bound:.{digits}f}'


def robustness(runs):
    """(markdown, claim rows): per setting with two betas or more, each algorithm's final score
    at the smallest and the largest beta and its drop, paired by seed; the margin of the
    setting; the rows beta_keeps, beta_less and (locomotion) td3_or_exp."""
    learners = defaultdict(list)
    for r in runs:
        if r.algorithm in ALGORITHMS and plain(r):
            learners[setting(r)].append(r)
    lines, claims = [], []
    for name, group in sorted(learners.items()):
        betas = sorted({r.beta for r in group if r.algorithm == 'dexr'})
        if len(betas) < 2:
            continue
        low, high = betas[0], betas[-1]
        maze = group[0].is_maze
        digits = 2 if maze else 0
        margin = margin_for(runs, group[0], digits)
        score = 'success rate' if maze else 'return'
        lines += [f'### {name}: the drop from beta {low:g} to {high:g}', '',
                  f'Final {score}, mean over seeds with a 95% bootstrap interval; the drop is '
                  f'beta {low:g} minus beta {high:g} per seed (the seeds with both). The '
                  f'setting\'s {margin}.', '',
                  f'| algorithm | seeds | final at beta {low:g} | final at beta {high:g} | '
                  'drop (paired by seed) |', '|---|---|---|---|---|']
        drops, seeds = {}, {}
        for alg in ALGORITHMS:
            pairs = paired_by_seed([r for r in group if r.algorithm == alg], [low, high],
                            lambda r: r.final_score())
            if not pairs:
                continue
            f = np.array(list(pairs.values()))
            drops[alg], seeds[alg] = bootstrap_ci(f[:, 0] - f[:, 1]), len(pairs)
            lines.append(f'| {alg} | {len(pairs)} | {fmt_ci(bootstrap_ci(f[:, 0]), digits)} | '
                         f'{fmt_ci(bootstrap_ci(f[:, 1]), digits)} | '
                         f'{fmt_ci(drops[alg], digits)} |')
        lines.append('')
        if 'dexr' not in drops:
            continue
        span = f'beta {low:g} to {high:g}'
        figure = 'Fig. 3' if maze else 'Fig. 5, 8; Sec. 5.1'
        verdict = at_most(drops['dexr'], margin.value, digits, "DEXR's drop")
        start = bootstrap_ci([r.final_score() for r in group
                              if r.algorithm == 'dexr' and r.beta == low])
        if maze and start[2] <= margin.value:
            # A success rate that starts within the margin of 0 has nothing to keep.
            verdict = (f'not shown: nothing to keep, DEXR\'s success at beta {low:g} is '
                       f'{fmt_ci(start, digits)}, within the margin of 0')
        claims.append(('beta_keeps', f'| DEXR keeps its {score} as beta grows: its own drop '
                                     f'from {span} at most the margin ({name}) | {figure} | '
                                     f'drop in final {score}, paired by seed: '
                                     f'{fmt_ci(drops["dexr"], digits)} (n = {seeds["dexr"]} '
                                     f'seeds); {margin} | {verdict} |'))
        for other, title in (('exp', 'Exp'), ('derl', 'DeRL')):
            if other not in drops:
                continue
            verdict = explained(drops['dexr'], {other: drops[other]}, higher_is_better=False,
                                 what="'s drop")
            claims.append(('beta_less', f'| DEXR loses less {score} than {title} from {span} '
                                        f'({name}) | {figure} | drop in final '
                                        f'{score}, paired by seed: dexr '
                                        f'{fmt_ci(drops["dexr"], digits)}, {other} '
                                        f'{fmt_ci(drops[other], digits)} (n = '
                                        f'{seeds["dexr"]}, {seeds[other]} seeds) | {verdict} |'))
        if not maze:
            claims += _td3_or_exp(runs, group, name, low, margin)
    return '\n'.join(lines), claims


def _td3_or_exp(runs, group, name, beta, margin):
    """Sec. 5.1: DEXR at the smallest beta against the better of Exp (same beta) and TD3."""
    finals = {'dexr': [r.final_score() for r in group if r.algorithm == 'dexr'
                       and r.beta == beta],
              'exp': [r.final_score() for r in group if r.algorithm == 'exp' and r.beta == beta],
              'td3': [r.final_score() for r in runs if r.algorithm == 'td3' and plain(r)
                      and setting(r) == name]}
    cis = {alg: bootstrap_ci(v) for alg, v in finals.items() if v}
    rivals = {alg: ci for alg, ci in cis.items() if alg != 'dexr' and np.isfinite(ci[0])}
    if 'dexr' not in cis or not rivals:
        return []
    better = max(rivals, key=lambda alg: rivals[alg][0])
    label = f'exp (beta {beta:g})' if better == 'exp' else 'td3'
    diff = unpaired_difference(finals['dexr'], finals[better])
    verdict = at_least(diff, -margin.value, 0, f'dexr - {better}')
    said = ', '.join(f'{"exp" if a == "exp" else "td3"} {fmt_ci(ci, 0)}'
                     for a, ci in sorted(rivals.items()))
    return [('td3_or_exp', f'| DEXR is favourable or comparable to the better of Exp and TD3 '
                           f'({name}, beta {beta:g}) | Sec. 5.1, Fig. 5a | final return: dexr '
                           f'{fmt_ci(cis["dexr"], 0)} vs {said}; the better by mean: {label}; '
                           f'dexr - {better} (seeds resampled per cell) {fmt_ci(diff, 0)}, at '
                           f'least -{margin.value:.0f} (n = {len(finals["dexr"])}, '
                           f'{len(finals[better])} seeds); {margin} | {verdict} |')]
