"""The page against the paper, claim by claim (issue 47 item 1): one row per claim of the paper
that this project tests, its status decided by the verdict rows (never kept by hand), and the
rows that decide it.

A claim's deciding rows are the verdict rows of its key (claims.py) whose setting matches it,
at the largest budget each task ran (the closest to the paper's). Status: "reproduced" where
every deciding row says yes; "not reproduced" where every one says no; "not reproduced in k of
n settings" where some say no; "not shown at these seeds" otherwise; "not run" (with why and
what it costs) where no row tests it.
"""
import re
from dataclasses import dataclass

MAZES = ('PointMaze-MediumUMaze', 'PointMaze-LargeUMaze', 'PointMaze-MediumMaze',
         'PointMaze-LargeMaze')
_SETTING = re.compile(r'\(([^()]*(?:\([^()]*\)[^()]*)*)\)')
_BUDGET = re.compile(r'(\d+)k steps')
_BETA = re.compile(r'\bbeta (\d+(?:\.\d+)?)\b')


@dataclass(frozen=True)
class PaperClaim:
    claim: str
    paper: str
    keys: tuple = ()              # verdict row keys (claims.py) that test it
    task: str = None              # only rows of this task (None: any)
    beta: str = None              # only rows at this beta (None: any)
    not_run: str = ''             # why no row tests it, and what it would cost
    needs: tuple = ()             # cells a deciding row must have compared with (its text)
    remedy_not_run: str = ''      # why no remedy's row tests it, where the campaign plans none
    nets: str = None              # only rows at these widths, e.g. '(256, 256)' (None: any)


def _maze_claims():
    out = []
    for maze in MAZES:
        short = maze.split('-', 1)[1]
        for beta in ('1', '10000'):
            planned = maze == MAZES[0] or beta != '1'
            out.append(PaperClaim(f'DEXR solves {short} more often than td3, Exp and DeRL at '
                                  f'beta {beta}', 'Fig. 3', ('maze',), maze, beta,
                                  _MAZE_NOT_RUN.get(maze, ''), ('td3', 'exp', 'derl'),
                                  '' if planned else _LAYOUTS_AT_BETA_1))
    # The paper's width (A.4.1), where only td3 runs beside DEXR (maze-remedy-256.yaml).
    for beta in ('1', '10000'):
        out.append(PaperClaim(f'DEXR solves MediumUMaze more often than every baseline run at '
                              f"the paper's width (256, 256) (td3 at least), at beta {beta}",
                              'Fig. 3, A.4.1', ('maze',),
                              MAZES[0], beta, _WIDTH_NOT_RUN, ('td3',), nets='(256, 256)'))
    return out


_LAYOUTS_AT_BETA_1 = ('not in the campaign: maze-remedy-layouts-150k.yaml runs beta 10000 only '
                      '(beta 1 would add dexr, exp and derl: 15 runs, about 2 hours of a 2-core '
                      'host per layout)')

_WIDTH_NOT_RUN = ("not under TD3's own update at this width: maze-256.yaml runs it (dexr at "
                  'beta 1 and 10000, and td3: 15 runs of about 50 minutes on a 2-core host)')

_NO_REMEDY_Q = ('not in the campaign: Fig. 9 is read on locomotion, and no remedy grid runs '
                'derl there (hopper-remedy.yaml: dexr and td3)')

_MAZE_NOT_RUN = {
    maze: "not under TD3's own update (only with the remedy): a 150k grid of its 35 runs costs "
          'about 4 hours of a 2-core host at (64, 64)'
    for maze in ('PointMaze-MediumMaze', 'PointMaze-LargeMaze')
}

PAPER_CLAIMS = (
    *_maze_claims(),
    PaperClaim('DEXR covers more of the maze with its collected data', 'Fig. 4a',
               ('coverage',), needs=('td3', 'derl')),
    PaperClaim("ext's exploitation trajectories reach the goal where DeRL's and Exp's do not",
               'Fig. 4b', ('exploit',), needs=('exp', 'derl')),
    PaperClaim("DEXR keeps its return as beta grows (its own drop within a margin)",
               'Fig. 5, 8', ('beta_keeps',)),
    PaperClaim('DEXR loses less return than Exp and DeRL as beta grows', 'Fig. 5, 8',
               ('beta_less',)),
    PaperClaim('DEXR is favourable or comparable to the better of Exp and TD3', 'Sec. 5.1',
               ('td3_or_exp',)),
    PaperClaim('DeRL over-estimates its Q', 'Fig. 9', ('q_derl_over',),
               remedy_not_run=_NO_REMEDY_Q),
    PaperClaim('DEXR estimates its Q accurately', 'Fig. 9', ('q_dexr_accurate',),
               remedy_not_run=_NO_REMEDY_Q),
    PaperClaim("DEXR's Q error is smaller than DeRL's", 'Fig. 9', ('q_size',),
               remedy_not_run=_NO_REMEDY_Q),
    PaperClaim("DEXR's Bellman error stays below DeRL's", 'Fig. 9', ('bellman',),
               remedy_not_run=_NO_REMEDY_Q),
    PaperClaim('DEXR is not sensitive to the truncation probability p', 'Fig. 10',
               ('schedule',), remedy_not_run='not in the campaign: no remedy grid varies p'),
    PaperClaim('td3 fails on Large-Maze', 'A.2.1', ('td3_fails',), 'PointMaze-LargeMaze',
               not_run='not under TD3\'s own update yet: maze-largemaze-td3.yaml runs it (td3, 5 '
               'seeds: about 25 minutes of one core)'),
    PaperClaim("Exp is unstable on the mazes at small beta (its success swings between "
               "evaluations more than DEXR's)", 'A.2.1', ('exp_unstable',), beta='1'),
    PaperClaim('Exp fails on the mazes at large beta', 'A.2.1', ('exp_fails',), beta='10000'),
    PaperClaim('DEXR-LSVI-UCB finds a near-optimal policy, as LSVI-UCB does', 'App. B',
               not_run='not a verdict row: docs/lsvi.md reports its run '
               '(python -m dexr_ros.lsvi_compare, about 2 minutes)'),
)


def verdict_of(row):
    return row.rstrip(' |').rsplit('| ', 1)[-1].split(':')[0].strip()


def setting_of(row):
    """(task, budget in k steps, beta or None, the setting's text) of a verdict row."""
    claim = row.strip('| ').split(' | ')[0]
    found = _SETTING.findall(claim)
    text = found[-1] if found else ''
    task = text.split(',')[0].strip() if text else ''
    budget = _BUDGET.search(text)
    beta = _BETA.search(text)
    return task, int(budget.group(1)) if budget else 0, beta.group(1) if beta else None, text


def deciding_rows(claim, keyed_rows):
    """The verdict rows that decide a claim: its keys and setting, at each task's largest
    budget."""
    rows = []
    for key, row in keyed_rows:
        if key not in claim.keys:
            continue
        task, budget, beta, text = setting_of(row)
        if claim.task and task != claim.task or claim.beta and beta != claim.beta:
            continue
        if claim.nets and f'{claim.nets} nets' not in text:
            continue
        compared = row.rstrip(' |').rsplit('| ', 1)[0]     # the row but its verdict
        if not all(re.search(rf'\b{name}\b', compared) for name in claim.needs):
            continue            # e.g. the remedy's td3 cell ran, its exp and derl not yet
        rows.append((task, budget, row))
    largest = {}
    for task, budget, _ in rows:
        largest[task] = max(largest.get(task, 0), budget)
    return [row for task, budget, row in rows if budget == largest[task]]


def status(rows, not_run=''):
    if not rows:
        return f'not run: {not_run}' if not_run else 'not run: no verdict row tests it'
    said = [verdict_of(r) for r in rows]
    yes, no = said.count('yes'), said.count('no')
    if yes == len(said):
        return 'reproduced'
    if no == len(said):
        return 'not reproduced'
    if no:
        return f'not reproduced in {no} of {len(said)} settings'
    return 'not shown at these seeds' + (f' ({yes} of {len(said)} settings yes)' if yes else '')


def remedies(keyed_rows):
    """The actor remedies (issue 46) that have verdict rows ('<remedy>:<key>')."""
    return sorted({key.split(':', 1)[0] for key, _ in keyed_rows if ':' in key})


def _decided(rows):
    return '; '.join(f'{setting_of(r)[3]}: {verdict_of(r)}' for r in rows) or '-'


def claims_table(keyed_rows):
    """Markdown: one row per paper claim, with its status under the paper's update and the rows
    that decide it; then, per actor remedy that ran, its status and rows (never pooled)."""
    labels = remedies(keyed_rows)
    head = ['the paper says', 'where', "here (the paper's update)", 'decided by']
    for label in labels:
        head += [f'with the actor remedy {label}', 'decided by']
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for claim in PAPER_CLAIMS:
        rows = deciding_rows(claim, keyed_rows)
        cells = [claim.claim, claim.paper, status(rows, claim.not_run), _decided(rows)]
        for label in labels:
            remedied = PaperClaim(claim.claim, claim.paper,
                                  tuple(f'{label}:{k}' for k in claim.keys), claim.task,
                                  claim.beta, needs=claim.needs, nets=claim.nets)
            rows = deciding_rows(remedied, keyed_rows)
            cells += [status(rows, claim.remedy_not_run or (
                'the campaign with it has not reached this yet' if claim.keys else claim.not_run)),
                      _decided(rows)]
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines) + '\n'
