"""The actor remedies (issue 46) on the results page: their runs answer each question apart from
the paper's update's, and rule 3 of the remedy study compares them cell by cell: does a remedy
lower the return (or the success) of the same cell under TD3's own update?"""
from collections import defaultdict

from .claims import budget, cell_setting, interval_verdict, is_plain_run
from .stats import ONE_SEED, bootstrap_ci, fmt_ci, one_value


def by_actor_update(runs):
    """[(remedy label, its runs)], the paper's update ('') first; never pooled."""
    groups = defaultdict(list)
    for r in runs:
        groups[r.actor].append(r)
    return sorted(groups.items(), key=lambda kv: (kv[0] != '', kv[0]))


def remedy_row(row, label):
    """A verdict row of a remedy's runs, its claim marked with the remedy."""
    cells = row.split(' | ')
    cells[0] += f' [actor update {label}]'
    return ' | '.join(cells)


def _cell(r):
    """What a remedy cell and its twin under TD3's own update share: the setting, the
    algorithm, its intrinsic model and what it predicts (the s' - s cells are not twins of
    the s' ones), and beta."""
    model = '' if r.algorithm == 'td3' else f'{r.intrinsic}/{r.intrinsic_target}'
    return (cell_setting(r), r.algorithm, model, r.beta)


def remedy_cost(runs):
    """(markdown, [(key, row)]): for every cell run under a remedy and under TD3's own update
    (same task, budget, widths, algorithm and beta), the remedy's final score against the
    paper's update's: 'no' where the remedy's interval lies wholly below (rule 3 reports it),
    'yes' where wholly above, else 'not shown'."""
    cells = defaultdict(lambda: defaultdict(list))
    for r in runs:
        if budget(r) and is_plain_run(r) and r.algorithm != 'eipo':
            cells[_cell(r)][r.actor].append(r)
    lines, rows = [], []
    for (setting, alg, model, beta), by in sorted(cells.items()):
        if '' not in by or len(by) < 2:
            continue
        plain = by['']
        ref = bootstrap_ci([r.final_score() for r in plain])
        digits = 2 if plain[0].is_maze else 0
        name = alg if alg == 'td3' else f'{alg} ({model.split("/")[0]}), beta {beta:g}'
        for label, rs in sorted(by.items()):
            if not label:
                continue
            ours = bootstrap_ci([r.final_score() for r in rs])
            verdict = interval_verdict(ours, ref)
            said = {'yes': 'yes: its interval lies above', 'no': 'no: the remedy lowers it, '
                    'the intervals apart', 'not shown': f'not shown: {ONE_SEED}'
                    if one_value(ours, ref) else 'not shown: the intervals overlap'}
            rows.append(('remedy_cost', f'| the remedy {label} scores no less than TD3\'s own '
                         f'update ({setting}, {name}) | issue 46 | {fmt_ci(ours, digits)} '
                         f'({len(rs)} seeds) against {fmt_ci(ref, digits)} ({len(plain)} seeds) '
                         f'| {said[verdict]} |'))
    if rows:
        lines = ['| claim | | remedy against the paper\'s update | verdict |', '|---|---|---|---|',
                 *[row for _, row in rows]]
    return '\n'.join(lines), rows
