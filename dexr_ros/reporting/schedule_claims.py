"""Fig. 10 on the results page: a grid that varies DEXR's truncation schedule is a study of p
(its cells named by schedule, kept apart from the other questions' cells), with its table,
claim rows and figure (issue 41; split from claims.py)."""
from collections import defaultdict

import numpy as np

from ..core.config import is_maze
from .claims import (budget, cell_setting, combine_verdicts, equivalence, grouped_by,
                     interval_verdict, is_plain_run, paired_difference)
from .plotting import pyplot, save_figure
from .runs import short_schedule
from .scales import margin_for, setting as setting_of
from .stats import ONE_SEED, bootstrap_ci, fmt_ci, one_value


# --- Fig. 10: sensitivity to the truncation schedule ------------------------------------------
def schedule_study(runs):
    """The runs of a study of p: dexr cells that differ only in their truncation schedule
    (the same setting, beta and seed under more than one). They answer Fig. 10 and are never
    pooled into the other questions' cells; every other run of the grid is."""
    seen = defaultdict(set)
    for r in runs:
        if r.algorithm == 'dexr':
            seen[cell_setting(r), r.beta, r.seed, r.intrinsic, r.suffix].add(r.truncation)
    return [r for r in runs if r.algorithm == 'dexr'
            and len(seen[cell_setting(r), r.beta, r.seed, r.intrinsic, r.suffix]) > 1]


def paper_schedule(run):
    """A.5's schedule of the run's task over its budget, as the runs record a schedule."""
    from ..core.config import paper_truncation
    t = paper_truncation(run.task, budget(run), run.start_steps)
    return (t.truncation_p, t.truncation_p_final, t.truncation_decay_steps)


def schedule_sensitivity(study, runs):
    """(markdown, claim rows) of Fig. 10 from a study of p (`study`: dexr under several
    schedules), with Exp's runs of the same setting and beta from `runs` beside it (Exp has
    no switch). The claim, per setting and beta: every schedule's final return lies within the
    equivalence margin of the paper's own schedule (A.5), by the paired difference per seed."""
    exp = grouped_by([r for r in runs if r.algorithm == 'exp' and is_plain_run(r)], 'task', 'beta')
    lines, claims = [], []
    for (setting,), group in sorted(grouped_by([r for r in study if r.algorithm == 'dexr'
                                         and is_plain_run(r)], 'task').items()):
        reference = paper_schedule(group[0])
        schedules = sorted({r.truncation for r in group}, key=lambda s: (s != reference, s))
        lines += [f'### {setting}: DEXR under {len(schedules)} schedules of p', '',
                  f"The paper's schedule (A.5) is {short_schedule(reference)}; a falling p "
                  'falls from the end of the random warm-up to the end of the budget. Exp (no '
                  'switch) at the same beta, from the grid that ran it, where there is one.', '',
                  '| beta | schedule (p) | seeds | final | mean over evaluations | int acted | '
                  "final - paper's schedule (paired) |", '|---|---|---|---|---|---|---|']
        for beta in sorted({r.beta for r in group}):
            at = {s: [r for r in group if r.beta == beta and r.truncation == s]
                  for s in schedules}
            ref = at.get(reference) or []
            finals = {s: bootstrap_ci([r.final_score() for r in rs]) for s, rs in at.items()
                      if rs}
            ref_ci = finals[reference] if ref else bootstrap_ci([])
            maze = group[0].is_maze
            digits = 2 if maze else 0
            # The setting's scale from the grids' cells (the same margin as every other row of
            # the setting), from the study's own where no grid has the setting.
            main = [r for r in runs if is_plain_run(r) and setting_of(r) == setting]
            margin = margin_for(main or study, group[0], digits)
            verdicts, diffs, single = [], [], False
            for s, rs in at.items():
                if not rs:
                    continue
                shares = [r.int_share() for r in rs]
                share = f'{np.nanmean(shares):.0%}' if np.isfinite(shares).any() else '-'
                diff = '-'
                if s != reference and ref:
                    d = paired_difference(rs, ref, lambda r: r.final_score())
                    verdicts.append(equivalence(d, margin.value, digits).split(':')[0])
                    single = single or one_value(d)
                    diffs.append(f'{short_schedule(s)}: {fmt_ci(d, digits)}')
                    diff = fmt_ci(d)
                lines.append(f'| {beta:g} | {short_schedule(s)} | {len(rs)} | '
                             f'{fmt_ci(finals[s])} | '
                             f'{fmt_ci(bootstrap_ci([r.mean_score() for r in rs]))} | {share} | '
                             f'{diff} |')
            exp_rs = exp.get((setting, beta), [])
            if exp_rs:
                exp_ci = bootstrap_ci([r.final_score() for r in exp_rs])
                lines.append(f'| {beta:g} | exp (no switch) | {len(exp_rs)} | {fmt_ci(exp_ci)} | '
                             f'{fmt_ci(bootstrap_ci([r.mean_score() for r in exp_rs]))} | - | - |')
                # The figure's other reading: whatever p, DEXR above Exp (each schedule's
                # interval beyond Exp's).
                verdict = combine_verdicts([interval_verdict(ci, exp_ci) for ci in finals.values()])
                said = {'yes': "every schedule's interval lies above Exp's",
                        'no': "a schedule's interval lies below Exp's",
                        'not shown': ONE_SEED if one_value(exp_ci, *finals.values())
                        else "a schedule's interval overlaps Exp's"}[verdict]
                why = (f'final: exp {fmt_ci(exp_ci, digits)} (n = {len(exp_rs)}); dexr '
                       + '; '.join(f'{short_schedule(s)} {fmt_ci(ci, digits)}'
                                   for s, ci in finals.items()) + f' (n = {len(ref)} seeds)')
                claims.append(('schedule_exp', f'| DEXR returns more than Exp under every '
                                               f'schedule of p ({setting}, beta {beta:g}) | '
                                               f'Fig. 10 | {why} | {verdict}: {said} |'))
            if not verdicts:
                continue
            verdict = combine_verdicts(verdicts)
            said = {'yes': 'every difference lies inside the margin',
                    'no': 'a difference lies beyond the margin',
                    'not shown': 'a difference rests on one paired seed, no interval'
                    if single else 'a difference reaches beyond the margin'}[verdict]
            score = 'success rate' if maze else 'return'
            why = (f"final {score} minus the paper's schedule's ({short_schedule(reference)}, "
                   f'{fmt_ci(ref_ci, digits)}), paired by seed: ' + '; '.join(diffs)
                   + f' (n = {len(ref)} seeds; {margin})')
            claims.append(('schedule', f'| DEXR is not sensitive to p ({setting}, beta {beta:g}):'
                                       f" every schedule's final {score} within the margin of "
                                       f"the paper's | Fig. 10 | {why} | {verdict}: {said} |"))
        lines.append('')
    return '\n'.join(lines), claims


def schedule_figure(study, runs, path):
    """Fig. 10: DEXR's final score per schedule of p (mean, 95% bootstrap interval over
    seeds), a panel per setting, one colour per beta; Exp at each beta as a level line."""
    group = grouped_by([r for r in study if r.algorithm == 'dexr' and is_plain_run(r)], 'task')
    if not group:
        return None
    exp = grouped_by([r for r in runs if r.algorithm == 'exp' and is_plain_run(r)], 'task', 'beta')
    plt = pyplot()
    settings = sorted(group.items())
    fig, axes = plt.subplots(1, len(settings), figsize=(5.2 * len(settings), 3.8),
                             squeeze=False)
    for ax, ((setting,), rs) in zip(axes[0], settings):
        reference = paper_schedule(rs[0])
        schedules = sorted({r.truncation for r in rs}, key=lambda s: (s != reference, s))
        betas = sorted({r.beta for r in rs})
        width = 0.8 / len(betas)
        for bi, beta in enumerate(betas):
            cis = np.array([bootstrap_ci([r.final_score() for r in rs
                                          if r.beta == beta and r.truncation == s])
                            for s in schedules])
            xs = np.arange(len(schedules)) + bi * width
            ax.errorbar(xs, cis[:, 0], yerr=[cis[:, 0] - cis[:, 1], cis[:, 2] - cis[:, 0]],
                        fmt='o', capsize=3, color=f'C{bi}', label=f'dexr, beta {beta:g}')
            if exp.get((setting, beta)):
                m, lo, hi = bootstrap_ci([r.final_score() for r in exp[setting, beta]])
                ax.axhline(m, ls='--', lw=1, color=f'C{bi}', label=f'exp, beta {beta:g}')
                ax.axhspan(lo, hi, color=f'C{bi}', alpha=0.1, lw=0)
        ax.set_xticks(np.arange(len(schedules)) + width * (len(betas) - 1) / 2)
        ax.set_xticklabels([short_schedule(s) + ('\n(paper)' if s == reference else '')
                            for s in schedules], fontsize=7)
        task, rest = setting.split(', ', 1)
        ax.set(title=f'{task}\n{rest}', xlabel='p (initial -> final)',
               ylabel='final success rate' if is_maze(task) else 'final return')
        ax.title.set_fontsize(9)
        ax.grid(alpha=0.3, axis='y')
        ax.legend(fontsize=7)
    fig.suptitle('Final score against the truncation schedule (mean, 95% bootstrap interval '
                 'over seeds)')
    return save_figure(fig, path)
