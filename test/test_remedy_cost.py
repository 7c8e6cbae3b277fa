"""The actor remedies on the results page (issue 46): never pooled with the paper's update, and
rule 3's comparison cell by cell."""
from dataclasses import replace

from dexr_ros.reporting.remedy_cost import by_actor_update, remedy_cost, remedy_row
from test_claims_issue47 import _run


def test_a_remedy_is_compared_with_the_same_cell_under_tds3s_own_update_and_never_pooled():
    plain = [_run('Hopper', 'dexr', 1.0, s, [100, 300 + s]) for s in range(5)]
    lower = [replace(_run('Hopper', 'dexr', 1.0, s, [100, 100 + s]), actor='pen1')
             for s in range(5)]
    close = [replace(_run('Hopper', 'dexr', 1.0, s, [100, 299 + 2 * s]), actor='qnorm')
             for s in range(5)]
    groups = dict(by_actor_update(plain + lower + close))
    assert sorted(groups) == ['', 'pen1', 'qnorm'] and len(groups['']) == 5
    _, rows = remedy_cost(plain + lower + close)
    said = {row.split('the remedy ')[1].split(' ')[0]: row.rstrip(' |').rsplit('| ', 1)[-1]
            for _, row in rows}
    assert said['pen1'].startswith('no: the remedy lowers it')
    assert said['qnorm'].startswith('not shown')
    # a cell with no plain twin is not compared; a remedy's own rows are marked with it
    assert remedy_cost(lower)[1] == []
    assert remedy_row('| DEXR does it (Hopper, 30k steps) | Fig. 5 | 1 | yes |', 'pen1') \
        .startswith('| DEXR does it (Hopper, 30k steps) [actor update pen1] |')


def test_a_cell_whose_model_predicted_another_target_is_not_its_twin():
    plain = [replace(_run('Hopper', 'dexr', 1.0, s, [100, 300 + s]), intrinsic_target='delta')
             for s in range(5)]
    remedied = [replace(_run('Hopper', 'dexr', 1.0, s, [100, 100 + s]), actor='pen1')
                for s in range(5)]
    assert remedy_cost(plain + remedied)[1] == []
