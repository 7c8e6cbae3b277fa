"""The per-claim table at the top of the results page (issue 47 item 1): each paper claim's
status comes from the verdict rows that decide it, at each task's largest budget."""
from dexr_ros.reporting.paper_claims import PaperClaim, claims_table, deciding_rows, status


def row(task, budget, verdict, beta=None):
    beta = f', beta {beta}' if beta else ''
    return (f'| DEXR does it ({task}, {budget}k steps, (64, 64) nets{beta}) | Fig. 3 | '
            f'dexr 0.5 vs derl 0.1, exp 0.1, td3 0.1 | {verdict}: because |')


def test_a_claim_is_decided_by_its_rows_at_each_tasks_largest_budget():
    claim = PaperClaim('DEXR solves it', 'Fig. 3', ('maze',), 'PointMaze-MediumUMaze', '1')
    rows = [('maze', row('PointMaze-MediumUMaze', 50, 'no', 1)),
            ('maze', row('PointMaze-MediumUMaze', 150, 'yes', 1)),
            ('maze', row('PointMaze-MediumUMaze', 150, 'no', 10000)),     # another beta
            ('maze', row('PointMaze-LargeUMaze', 150, 'no', 1)),          # another layout
            ('coverage', row('PointMaze-MediumUMaze', 150, 'no', 1))]     # another key
    decided = deciding_rows(claim, rows)
    assert decided == [rows[1][1]]
    assert status(decided) == 'reproduced'


def test_the_status_says_only_what_the_rows_say():
    yes, no, unknown = (row('Hopper', 30, v) for v in ('yes', 'no', 'not shown'))
    assert status([yes, yes]) == 'reproduced'
    assert status([no, no]) == 'not reproduced'
    assert status([yes, no, unknown]) == 'not reproduced in 1 of 3 settings'
    assert status([yes, unknown]) == 'not shown at these seeds (1 of 2 settings yes)'
    assert status([], 'never run here') == 'not run: never run here'


def test_every_paper_claim_gets_a_row_and_the_page_has_none_by_hand():
    from dexr_ros.reporting.paper_claims import PAPER_CLAIMS
    table = claims_table([('maze', row('PointMaze-MediumUMaze', 150, 'no', 10000))])
    lines = table.splitlines()[2:]
    assert len(lines) == len(PAPER_CLAIMS)
    medium = [line for line in lines if 'MediumUMaze more often' in line and 'beta 10000' in
              line.split(' | ')[0]]
    assert medium and '| not reproduced |' in medium[0]
    assert all(' not run: ' in line or ' | - |' not in line for line in lines)


def test_a_row_that_compared_fewer_cells_than_the_claim_names_does_not_decide_it():
    """The remedy's td3 cell lands before its exp and derl cells: a row against td3 alone
    must not make 'more often than td3, Exp and DeRL' reproduced."""
    claim = PaperClaim('DEXR solves it', 'Fig. 3', ('maze',), 'PointMaze-MediumUMaze', '1',
                       needs=('td3', 'exp', 'derl'))
    setting = '(PointMaze-MediumUMaze, 150k steps, (64, 64) nets, beta 1)'
    partial = ('maze', f'| DEXR solves the sparse maze more often than td3 {setting} | Fig. 3 | '
                       'final success: dexr 0.9 vs td3 0.1 | yes: beyond every other |')
    whole = ('maze', f'| DEXR solves the sparse maze more often than derl, exp and td3 '
                     f'{setting} | Fig. 3 | final success: dexr 0.9 vs derl 0.1, exp 0.1, td3 0.1 '
                     '| yes: beyond every other |')
    assert deciding_rows(claim, [partial]) == []
    assert status(deciding_rows(claim, [partial]), 'not yet') == 'not run: not yet'
    assert deciding_rows(claim, [partial, whole]) == [whole[1]]


def test_a_remedy_column_says_where_the_campaign_plans_no_run_and_where_it_is_behind():
    """With a remedy's rows on the page, its column tells a claim the campaign does not run
    (the other layouts at beta 1) from one it has not reached yet."""
    remedy = ('qnorm-pen0.01:maze', row('PointMaze-MediumUMaze', 150, 'no', 10000))
    lines = claims_table([remedy]).splitlines()[2:]

    def line(maze, beta):
        [found] = [x for x in lines if f'solves {maze} more often than td3, Exp' in x and
                   x.split(' | ')[0].endswith(f'beta {beta}')]
        return found
    assert 'not in the campaign: maze-remedy-layouts-150k.yaml runs beta 10000 only' in \
        line('LargeUMaze', 1)
    assert 'the campaign with it has not reached this yet' in line('LargeUMaze', 10000)
    assert 'not in the campaign' not in line('MediumUMaze', 1)


def test_the_papers_width_is_decided_by_its_own_rows_only():
    """(256, 256) runs td3 beside DEXR only: its claim takes the (256, 256) row, and the
    (64, 64) row of the same task, beta and budget does not decide it."""
    from dexr_ros.reporting.paper_claims import PAPER_CLAIMS
    [claim] = [c for c in PAPER_CLAIMS if c.nets == '(256, 256)' and c.beta == '10000']

    def versus_td3(nets, verdict):
        return ('maze', f'| DEXR solves the sparse maze more often than td3 (PointMaze-'
                        f'MediumUMaze, 150k steps, {nets} nets, beta 10000) | Fig. 3 | '
                        f'final success: dexr 0.9 vs td3 0.1 | {verdict}: because |')
    narrow, wide = versus_td3('(64, 64)', 'no'), versus_td3('(256, 256)', 'yes')
    assert deciding_rows(claim, [narrow, wide]) == [wide[1]]
    assert deciding_rows(claim, [narrow]) == []
    assert status(deciding_rows(claim, [narrow]), claim.not_run).startswith(
        "not run: not under TD3's own update at this width")


def test_the_remedy_column_keeps_the_width_filter():
    """The remedy's rows are the only ones at (256, 256) so far: its column of the width's
    line must take the (256, 256) row and not the (64, 64) one."""
    def remedy_row(nets, verdict):
        return ('qnorm-pen0.01:maze', f'| DEXR solves the sparse maze more often than td3 '
                f'(PointMaze-MediumUMaze, 150k steps, {nets} nets, beta 10000) [actor update '
                f'qnorm-pen0.01] | Fig. 3 | final success: dexr 0.9 vs td3 0.1 | {verdict}: x |')
    lines = claims_table([remedy_row('(64, 64)', 'yes'), remedy_row('(256, 256)', 'no')]) \
        .splitlines()[2:]
    [width] = [x for x in lines if "(256, 256) (td3 at least), at beta 10000" in x]
    assert '| not reproduced |' in width and '(64, 64)' not in width
