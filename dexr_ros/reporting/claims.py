"""The evidence issue's questions, answered from finished runs: tables and claim rows.

Every interval is a 95% percentile bootstrap over seeds (report.bootstrap_ci). Three verdicts,
one rule both ways (issue 41): "yes" where the intervals separate in the claimed direction,
"no" where they separate the other way, "not shown" otherwise. A claim of equivalence (the ROS
graph against the in-process runner, bf16 against fp32, our TD3 against SB3's) is "yes" where
the interval of the difference lies inside a stated margin, "no" where it lies outside it, and
"not shown" otherwise. Each row says which numbers decided it. Every margin is on the
setting's own scale (reporting/scales.py, issue 47): a share of the best mean final return any
cell of the setting reached, or an absolute success margin on a maze; the row states it.
"""
from collections import defaultdict

import numpy as np

from ..core.config import is_maze
from .plotting import COLORS, pyplot, save_figure
from .runs import coverage_of
from .scales import margin_for
from .stats import ONE_SEED, bootstrap_ci, fmt_ci, one_value

BETA_ALGORITHMS = ('dexr', 'exp', 'derl')
MAZE_ALGORITHMS = ('td3', 'dexr', 'exp', 'derl', 'eipo')


def is_plain_run(run):
    """In-process and fp32: the runs every question but steps 5 and bf16's is asked of."""
    return not run.via_ros and run.precision == 'fp32'


def _name(run):
    """The algorithm as the claims name it: EIPO with the stage-switch rule it ran."""
    return f'eipo ({run.eipo_switch} switch)' if run.algorithm == 'eipo' else run.algorithm


def budget(run):
    steps = run.evals.get('env_steps')
    return int(steps.max()) if steps is not None and len(steps) else 0


def cell_setting(run):
    """'Hopper, 30k steps, (64, 64) nets': what the tables and claims name a cell by."""
    return f'{run.task}, {budget(run) // 1000}k steps, ({", ".join(map(str, run.hidden))}) nets'


def grouped_by(runs, *keys):
    """Runs grouped by attributes; 'task' also splits by budget and network size, so runs of
    one task from different grids are never pooled."""
    out = defaultdict(list)
    for r in runs:
        out[tuple(cell_setting(r) if k == 'task' else getattr(r, k) for k in keys)].append(r)
    return out


def paired_by_seed(runs, betas, score):
    """{seed: [score at each beta]} for the seeds that have every beta."""
    table = defaultdict(dict)
    for r in runs:
        table[r.seed][r.beta] = score(r)
    return {s: [v[b] for b in betas] for s, v in sorted(table.items()) if set(betas) <= set(v)}


VERDICTS = ('yes', 'no', 'not shown')


def interval_verdict(ours, other, higher_is_better=True):
    """'yes' if our interval lies beyond the other's in the better direction, 'no' if it lies
    beyond it in the worse one, else 'not shown'."""
    (m, lo, hi), (om, olo, ohi) = ours, other
    if not higher_is_better:
        m, lo, hi, om, olo, ohi = -m, -hi, -lo, -om, -ohi, -olo
    if not (np.isfinite(m) and np.isfinite(om)) or one_value(ours) or one_value(other):
        return 'not shown'
    if lo > ohi:
        return 'yes'
    if hi < olo:
        return 'no'
    return 'not shown'


def explained(ours, others, higher_is_better=True, what='mean'):
    """The combined verdict against several cells, with the names that decided it."""
    v = {name: interval_verdict(ours, o, higher_is_better) for name, o in sorted(others.items())}
    verdict = combine_verdicts(list(v.values()))
    if verdict == 'yes':
        return 'yes: its interval lies beyond every other'
    if verdict == 'no':
        side = 'higher' if higher_is_better else 'lower'
        return (f'no: {" and ".join(n for n, x in v.items() if x == "no")}{what} is {side}, '
                'the intervals apart')
    if one_value(ours):
        return f'not shown: {ONE_SEED}'
    return ('not shown: the intervals overlap ('
            + ', '.join(f'{n}: one seed only' if one_value(others[n]) else n
                        for n, x in v.items() if x == 'not shown') + ')')


def combine_verdicts(verdicts):
    if verdicts and all(v == 'yes' for v in verdicts):
        return 'yes'
    if any(v == 'no' for v in verdicts):
        return 'no'
    return 'not shown'


def paired_difference(ours, reference, score):
    """(mean, low, high) of score(ours) - score(reference) over the seeds both have."""
    a = {r.seed: score(r) for r in ours}
    b = {r.seed: score(r) for r in reference}
    return bootstrap_ci([a[s] - b[s] for s in sorted(set(a) & set(b))])


def equivalence(diff, margin, digits=1):
    """'yes' / 'no' / 'not shown' for "the same within +-margin", from the difference's interval,
    with the numbers that decided it."""
    m, lo, hi = diff
    if not (np.isfinite(m) and np.isfinite(margin)):
        return 'not shown: no scores or no margin'
    if one_value(diff):
        return 'not shown: one paired seed only, no interval'
    said = f'the difference {fmt_ci(diff, digits)}'
    bound = f'+-{margin:.{digits}f}'
    if -margin <= lo and hi <= margin:
        return f'yes: {said} lies inside {bound}'
    if lo > margin or hi < -margin:
        return f'no: {said} lies beyond {bound}'
    return f'not shown: {said} reaches beyond {bound}'


# --- step 2: robustness to beta (Fig. 5, 8) ----------------------------------------------------
def beta_robustness(runs):
    """(markdown, claim rows): per task and algorithm, the mean over betas of the final return
    and of the mean over evaluations, the spread across betas (max - min) and the drop from the
    smallest to the largest beta, each per seed and then bootstrapped over seeds."""
    eipo = grouped_by([r for r in runs if r.algorithm == 'eipo' and is_plain_run(r) and not r.is_maze],
               'task', 'eipo_switch')
    runs = [r for r in runs if r.algorithm in BETA_ALGORITHMS and is_plain_run(r)
            and not r.is_maze]
    lines, claims = [], []
    for (task,), group in sorted(grouped_by(runs, 'task').items()):
        betas = sorted({r.beta for r in group})
        if len(betas) < 2:
            continue
        lines += [f'### {task}: robustness to beta (betas {", ".join(f"{b:g}" for b in betas)})',
                  '', '| algorithm | seeds | mean over betas, final | mean over betas, mean over '
                  'evaluations | spread across betas, final | drop beta '
                  f'{betas[0]:g} -> {betas[-1]:g}, final |', '|---|---|---|---|---|---|']
        drops, seeds, means, eval_means = {}, {}, {}, {}
        for alg in BETA_ALGORITHMS:
            rs = [r for r in group if r.algorithm == alg]
            final = paired_by_seed(rs, betas, lambda r: r.final_score())
            mean = paired_by_seed(rs, betas, lambda r: r.mean_score())
            if not final:
                continue
            f = np.array(list(final.values()))
            m = np.array(list(mean.values()))
            drops[alg] = bootstrap_ci(f[:, 0] - f[:, -1])
            means[alg] = bootstrap_ci(f.mean(1))
            eval_means[alg] = bootstrap_ci(m.mean(1))
            seeds[alg] = len(final)
            lines.append(f'| {alg} | {len(final)} | {fmt_ci(means[alg])} | '
                         f'{fmt_ci(eval_means[alg])} | '
                         f'{fmt_ci(bootstrap_ci(f.max(1) - f.min(1)))} | '
                         f'{fmt_ci(drops[alg])} |')
        lines.append('')
        # The figures' other reading: across the betas, DEXR's curve lies above the rest, by
        # its final return and by its mean over evaluations (the area under the curve).
        for key, measure, cis in (('beta_mean', 'final return', means),
                                  ('beta_mean_evals', 'mean over evaluations', eval_means)):
            others = {alg: ci for alg, ci in cis.items() if alg != 'dexr'}
            if 'dexr' not in cis or not others:
                continue
            why = (f'{measure} averaged over betas {", ".join(f"{b:g}" for b in betas)}: dexr '
                   f'{fmt_ci(cis["dexr"], 0)} vs ' + ', '.join(
                       f'{alg} {fmt_ci(ci, 0)}' for alg, ci in sorted(others.items())))
            verdict = explained(cis['dexr'], others, what="'s mean")
            by = '' if key == 'beta_mean' else ', mean over evaluations'
            claims.append((key, f'| DEXR returns more than {" and ".join(sorted(others))} over '
                                f'the range of betas ({task}{by}) | Fig. 5, 8 | {why} | '
                                f'{verdict} |'))
        # Fig. 8 has EIPO too, at its one beta (A.4.2: it normalises the intrinsic reward), so
        # DEXR's mean over betas stands against EIPO's runs of the same task and budget.
        rules = sorted(rule for t, rule in eipo if t == task)
        for rule in rules if 'dexr' in means else ():
            rs = eipo[task, rule]
            ci = bootstrap_ci([r.final_score() for r in rs])
            name = (f'eipo (beta {", ".join(sorted({f"{r.beta:g}" for r in rs}))}, {rule} '
                    'switch)')
            why = (f'final return: dexr averaged over betas {fmt_ci(means["dexr"], 0)} vs {name} '
                   f'{fmt_ci(ci, 0)} (n = {seeds["dexr"]}, {len(rs)} seeds)')
            verdict = explained(means['dexr'], {name: ci}, what="'s mean")
            claims.append(('eipo', f'| DEXR returns more than EIPO ({task}, {rule} switch) | '
                                   f'Fig. 8 | {why} | {verdict} |'))
    return '\n'.join(lines), claims


def beta_figure(runs, path):
    """Final score against beta, mean and 95% bootstrap interval over seeds: one panel per
    task, budget and network size (runs of different grids are never pooled)."""
    runs = [r for r in runs if is_plain_run(r) and r.algorithm in BETA_ALGORITHMS + ('eipo', 'td3')]
    settings = sorted(grouped_by([r for r in runs if r.algorithm != 'td3'], 'task').items())
    td3 = grouped_by([r for r in runs if r.algorithm == 'td3'], 'task')
    if not settings:
        return None
    plt = pyplot()
    cols = min(4, len(settings))
    rows = -(-len(settings) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.6 * rows), squeeze=False)
    for ax in axes.flat[len(settings):]:
        ax.set_visible(False)
    for ax, ((setting,), group) in zip(axes.flat, settings):
        for alg in BETA_ALGORITHMS + ('eipo',):
            rs = [r for r in group if r.algorithm == alg]
            betas = sorted({r.beta for r in rs})
            if not betas:
                continue
            cis = np.array([bootstrap_ci([r.final_score() for r in rs if r.beta == b])
                            for b in betas])
            ax.errorbar(betas, cis[:, 0], yerr=[cis[:, 0] - cis[:, 1], cis[:, 2] - cis[:, 0]],
                        marker='o', capsize=3, color=COLORS[alg], label=alg)
        if td3.get((setting,)):     # no beta: a level line with its interval across the panel
            m, lo, hi = bootstrap_ci([r.final_score() for r in td3[setting,]])
            ax.axhline(m, color=COLORS['td3'], ls='--', lw=1.2, label='td3 (no beta)')
            ax.axhspan(lo, hi, color=COLORS['td3'], alpha=0.15, lw=0)
        task, rest = setting.split(', ', 1)
        ax.set_xscale('log')
        ax.set(title=f'{task}\n{rest}', xlabel='beta', ylabel='final success rate'
               if is_maze(task) else 'final return')
        ax.title.set_fontsize(9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle('Final score against beta (mean, 95% bootstrap interval over seeds)')
    return save_figure(fig, path)


# --- step 3: sparse navigation (Fig. 3, 4a) ----------------------------------------------------
def maze_results(runs):
    """(markdown, claim rows): success of the exploitation actor, final and mean over
    evaluations, and the coverage and goal hits of the collected data (Fig. 4a)."""
    runs = [r for r in runs if r.is_maze and is_plain_run(r) and r.algorithm in MAZE_ALGORITHMS]
    lines, claims = [], []
    for (task,), group in sorted(grouped_by(runs, 'task').items()):
        lines += [f'### {task}: success rate and coverage', '',
                  '| algorithm | beta | seeds | final success | mean success over evaluations '
                  '| free maze visited by the collected data | collection episodes reaching '
                  'the goal |', '|---|---|---|---|---|---|---|']
        stats = {}
        by_name = defaultdict(list)
        for r in group:
            by_name[_name(r), r.beta].append(r)
        for (alg, beta), rs in sorted(by_name.items(), key=lambda kv: (
                MAZE_ALGORITHMS.index(kv[0][0].split(' ')[0]), kv[0])):
            cov = [coverage_of(r) for r in rs]
            cov = [c for c in cov if c is not None]
            stats[alg, beta] = {'final': bootstrap_ci([r.final_score() for r in rs]),
                                'cover': bootstrap_ci([c[0] for c in cov]),
                                'swing': bootstrap_ci([r.swing() for r in rs])}
            hits = (f'{sum(c[1] for c in cov)} of {sum(c[2] for c in cov)}' if cov else '-')
            beta_s = '-' if alg == 'td3' else f'{beta:g}'
            lines.append(f'| {alg} | {beta_s} | {len(rs)} | {fmt_ci(stats[alg, beta]["final"], 2)}'
                         f' | {fmt_ci(bootstrap_ci([r.mean_score() for r in rs]), 2)} | '
                         f'{fmt_ci(stats[alg, beta]["cover"], 2)} | {hits} |')
        lines.append('')
        for metric, key, claim, fig in (
                ('final success', 'final', 'DEXR solves the sparse maze more often than {}',
                 'Fig. 3'),
                ('coverage', 'cover', 'DEXR covers more of the maze with its collected data',
                 'Fig. 4a')):
            for beta in sorted({b for a, b in stats if a == 'dexr'}):
                ours = stats['dexr', beta][key]
                # td3 has no beta and EIPO runs at its own (A.4.2: its intrinsic reward is
                # normalised), so they stand beside dexr at every beta; EIPO's is named.
                others = {(f'{a[:-1]}, beta {b:g})' if a.startswith('eipo') and b != beta
                           else a): v[key]
                          for (a, b), v in stats.items()
                          if a != 'dexr' and (b == beta or a == 'td3' or a.startswith('eipo'))
                          and np.isfinite(v[key][0])}     # e.g. no coverage recorded
                if not others or not np.isfinite(ours[0]):
                    continue
                verdict = explained(ours, others, what="'s mean")
                why = f'dexr {fmt_ci(ours, 2)} vs ' + ', '.join(
                    f'{a} {fmt_ci(o, 2)}' for a, o in sorted(others.items()))
                names = sorted(others)      # the cells this task has, not the ones it lacks
                title = claim.format(', '.join(names[:-1]) + ' and ' + names[-1]
                                     if len(names) > 1 else names[0])
                claims.append(('maze' if key == 'final' else 'coverage',
                               f'| {title} ({task}, beta {beta:g}) | {fig} | {metric}: {why} | '
                               f'{verdict} |'))
                if key == 'final':
                    claims += _exploitation_row(task, beta, ours, others)
        claims += _fails_row('td3_fails', 'td3', None, task, stats)
        exp_betas = sorted(b for a, b in stats if a == 'exp')
        if exp_betas:       # A.2.1: unstable at the small beta, failing at the large one
            claims += _exp_swing_row(task, exp_betas[0], stats)
            claims += _fails_row('exp_fails', 'exp', exp_betas[-1], task, stats)
    return '\n'.join(lines), claims


def _exploitation_row(task, beta, ours, others):
    """Fig. 4b: ext's exploitation reaches the goal where DeRL's and Exp's do not, read from
    the deterministic evaluations (the exploitation policy's rollouts) at the end."""
    rivals = {a: o for a, o in others.items() if a in ('derl', 'exp')}
    if not rivals:
        return []
    why = f'dexr (ext) {fmt_ci(ours, 2)} vs ' + ', '.join(
        f'{a} {fmt_ci(o, 2)}' for a, o in sorted(rivals.items()))
    verdict = explained(ours, rivals, what="'s mean")
    names = ' and '.join(f"{a}'s" for a in sorted(rivals))
    return [('exploit', f"| ext's exploitation reaches the goal more often than {names} "
                        f'({task}, beta {beta:g}) | Fig. 4b | final success of the evaluated '
                        f'actor: {why} | {verdict} |')]


def _fails_row(key, alg, beta, task, stats):
    """A.2.1: td3 fails, and Exp at a large beta (no success at the end): 'yes' where no
    seed's last evaluation reached the goal, 'no' where the interval of its final success lies
    above 0. `beta` None: the cell has none (td3)."""
    found = [v['final'] for (a, b), v in stats.items() if a == alg and beta in (None, b)]
    if not found or not np.isfinite(found[0][0]):
        return []
    ci = found[0]
    verdict = (f'not shown: {ONE_SEED}' if one_value(ci) else
               'yes: no seed reached the goal at its last evaluation' if ci[2] == 0 else
               'no: its interval lies above 0' if ci[1] > 0 else
               'not shown: some seeds reached the goal, the interval reaches 0')
    setting = task if beta is None else f'{task}, beta {beta:g}'
    return [(key, f'| {alg} fails ({setting}) | A.2.1 | final success: {alg} {fmt_ci(ci, 2)} | '
                  f'{verdict} |')]


def _exp_swing_row(task, beta, stats):
    """A.2.1: Exp "gets distracted constantly during the course of learning, leading to an
    unstable performance" at a small beta: its success moves more from one evaluation to the
    next, over the second half of the run, than DEXR's does at the same beta."""
    if ('dexr', beta) not in stats:
        return []
    exp, dexr = stats['exp', beta]['swing'], stats['dexr', beta]['swing']
    if not (np.isfinite(exp[0]) and np.isfinite(dexr[0])):
        return []
    verdict = {'yes': "yes: exp's interval lies above dexr's",
               'no': "no: exp's interval lies below dexr's",
               'not shown': f'not shown: {ONE_SEED}' if one_value(exp, dexr) else
               'not shown: the intervals overlap'}[interval_verdict(exp, dexr)]
    return [('exp_unstable', f"| Exp's success swings more between evaluations than DEXR's "
                             f'({task}, beta {beta:g}) | A.2.1 | mean change of success from '
                             f'one evaluation to the next, second half of the run: exp '
                             f'{fmt_ci(exp, 2)} vs dexr {fmt_ci(dexr, 2)} | {verdict} |')]


def _twins(runs, cell, keys):
    """The plain in-process fp32 runs of `cell`'s setting (`keys`), seeds, budget and networks:
    another grid's cell of the task at other widths is no twin (the bf16 check's (256, 256)
    maze runs beside evidence-ros' (64, 64) ones)."""
    first, seeds = cell[0], {r.seed for r in cell}
    return [r for r in runs if is_plain_run(r) and r.seed in seeds and budget(r) == budget(first)
            and r.hidden == first.hidden
            and all(getattr(r, k) == getattr(first, k) for k in keys)]


# --- step 5: the ROS graph beside its in-process twin ----------------------------------------
def ros_twin(runs):
    """(markdown, claim rows): each cell trained through the graph beside the same cell
    in-process, on the same seeds."""
    lines, claims = [], []
    graph = [r for r in runs if r.via_ros and r.precision == 'fp32']
    for (task, alg, beta), rs in sorted(grouped_by(graph, 'task', 'algorithm', 'beta').items()):
        twin = _twins(runs, rs, ('task', 'algorithm', 'beta'))
        if not twin:
            continue
        g, i = (bootstrap_ci([r.final_score() for r in x]) for x in (rs, twin))
        gm, im = (bootstrap_ci([r.mean_score() for r in x]) for x in (rs, twin))
        gc, ic = (bootstrap_ci([c[0] for c in map(coverage_of, x) if c is not None])
                  for x in (rs, twin))
        lines += [f'### {task}, {alg} beta {beta:g}: through the graph and in-process', '',
                  '| path | seeds | final | mean over evaluations | coverage of the collected '
                  'data |', '|---|---|---|---|---|',
                  f'| ROS graph | {len(rs)} | {fmt_ci(g, 2)} | {fmt_ci(gm, 2)} | '
                  f'{fmt_ci(gc, 2)} |',
                  f'| in-process | {len(twin)} | {fmt_ci(i, 2)} | {fmt_ci(im, 2)} | '
                  f'{fmt_ci(ic, 2)} |', '']
        digits = 2 if rs[0].is_maze else 1
        margin = margin_for(runs, rs[0], digits)
        verdict = equivalence(paired_difference(rs, twin, lambda r: r.final_score()),
                              margin.value, digits)
        cover = (f'; coverage: graph {fmt_ci(gc, 2)}, in-process {fmt_ci(ic, 2)}'
                 if np.isfinite(gc[0]) and np.isfinite(ic[0]) else '')
        claims.append(('ros', f'| the ROS graph learns like the in-process runner ({task}, '
                              f'{alg}, beta {beta:g}) | - | final: graph {fmt_ci(g, 2)}, '
                              f'in-process {fmt_ci(i, 2)} (n={len(rs)}){cover}; graph - '
                              f'in-process, paired by seed, within the {margin} | {verdict} |'))
    return '\n'.join(lines), claims


# --- issue 11: bf16 learns as well as fp32 before it may become a default ---------------------
def precision_comparison(runs):
    """(markdown, claim rows): each in-process cell trained in bf16 beside the same cell in
    fp32 (same task, algorithm, intrinsic model, beta, seeds and budget); equivalence (the
    module's rule) of the final score and of the mean over evaluations, paired by seed.
    (A bf16 cell better than fp32 beyond the margin also reads "no": not the same.)"""
    lines, claims = [], []
    low = [r for r in runs if not r.via_ros and r.precision != 'fp32']
    for (task, alg, model, beta, prec), rs in sorted(
            grouped_by(low, 'task', 'algorithm', 'intrinsic', 'beta', 'precision').items()):
        twin = _twins(runs, rs, ('task', 'algorithm', 'intrinsic', 'beta'))
        if not twin:
            continue
        digits = 2 if rs[0].is_maze else 1
        low_final, full_final = (bootstrap_ci([r.final_score() for r in x]) for x in (rs, twin))
        low_mean, full_mean = (bootstrap_ci([r.mean_score() for r in x]) for x in (rs, twin))
        name = alg if alg == 'td3' else f'{alg} ({model}), beta {beta:g}'
        lines += [f'### {task}, {name}: {prec} beside fp32', '',
                  '| precision | seeds | final | mean over evaluations |', '|---|---|---|---|',
                  f'| fp32 | {len(twin)} | {fmt_ci(full_final, digits)} | '
                  f'{fmt_ci(full_mean, digits)} |',
                  f'| {prec} | {len(rs)} | {fmt_ci(low_final, digits)} | '
                  f'{fmt_ci(low_mean, digits)} |', '']
        # Equivalence on both measures, the final score and the mean over evaluations, within
        # the one margin of the setting.
        margin = margin_for(runs, rs[0], digits)
        final, over = (equivalence(paired_difference(rs, twin, score), margin.value,
                                   digits).split(': ', 1)
                       for score in (lambda r: r.final_score(), lambda r: r.mean_score()))
        verdict = (f'{combine_verdicts([final[0], over[0]])}: final, {final[1]}; over evaluations, '
                   f'{over[1]}')
        claims.append(('precision', f'| {prec} learns as well as fp32 ({task}, {name}) | - '
                                    f'(issue 11: before {prec} may become a default) | final '
                                    f'{prec} {fmt_ci(low_final, digits)}, fp32 '
                                    f'{fmt_ci(full_final, digits)}; over evaluations {prec} '
                                    f'{fmt_ci(low_mean, digits)}, fp32 '
                                    f'{fmt_ci(full_mean, digits)} '
                                    f'(n={len(rs)}, {len(twin)}); {margin} | {verdict} |'))
    return '\n'.join(lines), claims
