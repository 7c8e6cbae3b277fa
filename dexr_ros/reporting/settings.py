"""Every grid's budget and network widths beside the paper's (issue 47 item 6), so a reader sees
how far each cell is from the paper's setting.

The paper states its networks (A.4.1: (256, 256) Q and actor networks for the TD3-based agents;
A.4.2: (64, 64) V and actor networks for EIPO) and its horizon (1000 steps per episode), but not
its training budgets: the text gives no number of env steps for any task.
"""
from collections import defaultdict

import yaml

from .scales import budget

PAPER_WIDTH = {'eipo': ((64, 64), 'A.4.2')}
TD3_WIDTH = ((256, 256), 'A.4.1')
NO_INTRINSIC = ('td3', 'sb3_td3')


def _intrinsic_width(run):
    """The intrinsic model's hidden widths from the run's config.yaml ('-' where it has none)."""
    try:
        agent = yaml.safe_load((run.path / 'config.yaml').read_text())['agent']
    except (OSError, KeyError, TypeError):
        return '-'
    hidden = (agent.get('intrinsic') or {}).get('hidden')
    return f'({", ".join(map(str, hidden))})' if hidden else '-'


def _width(hidden):
    return f'({", ".join(map(str, hidden))})'


def settings_table(grids):
    """Markdown: per grid (name, runs) and task, budget and widths, with the paper's beside."""
    lines = ['## Settings beside the paper\'s', '',
             "Each grid's budget (env steps per run) and network widths beside the paper's. The "
             'paper gives its networks (A.4.1: (256, 256) Q and actor networks for TD3, DEXR, '
             'Exp and DeRL; A.4.2: (64, 64) for EIPO) and a 1000-step horizon, but does not '
             'state its training budgets in the text, so no budget column can be compared with '
             "it. The intrinsic model's widths are not stated in the paper either.", '',
             '| grid | task | algorithms | seeds | budget (env steps) | actor/critic widths | '
             "paper's widths | intrinsic model widths | paper's budget |",
             '|---|---|---|---|---|---|---|---|---|']
    for name, runs in grids:
        groups = defaultdict(list)
        for r in runs:
            family = 'eipo' if r.algorithm == 'eipo' else 'td3'
            groups[r.task, budget(r), r.hidden, family].append(r)
        for (task, steps, hidden, family), rs in sorted(groups.items()):
            paper, where = PAPER_WIDTH.get(family, TD3_WIDTH)
            same = 'as the paper' if tuple(hidden) == paper else 'narrower' \
                if max(hidden) < max(paper) else 'other'
            # One config per algorithm with an intrinsic model (TD3 has none).
            first = {r.algorithm: r for r in reversed(rs) if r.algorithm not in NO_INTRINSIC}
            models = sorted({_intrinsic_width(r) for r in first.values()}) or ['-']
            lines.append(f'| {name} | {task} | {", ".join(sorted({r.algorithm for r in rs}))} | '
                         f'{len({r.seed for r in rs})} | {steps // 1000}k | {_width(hidden)} | '
                         f'{_width(paper)} ({where}; {same}) | {", ".join(models)} | '
                         'not stated |')
    return '\n'.join(lines + [''])
