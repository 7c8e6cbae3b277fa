"""The maze diagnosis's geometry and returns (issue 39), on hand-made data."""
import numpy as np
import pytest

from dexr_ros.reporting.maze_diagnosis import (coverage, discounted_returns, episode_ends,
                                              wall_distance)

TASK = 'PointMaze-MediumUMaze'   # 7 x 7 cells, x and y in [-3.5, 3.5]


def test_wall_distance_measures_to_the_nearest_block_face():
    # (0, 0) is the centre of the middle cell, row 3, column 3: a wall (the U's inner wall).
    # Cell (row 2, col 2) is free: its centre (-1, 1) lies 0.5 above the inner wall's top face
    # (y = 0.5) and 1.5 from the outer walls.
    xy = np.array([[-1.0, 1.0], [-1.0, 0.6], [0.0, 0.0]])
    assert wall_distance(xy, TASK) == pytest.approx([0.5, 0.1, 0.0])


def test_coverage_counts_free_quarter_cells():
    # One point per free quarter cell of a 5 x 5 interior minus the 3 inner-wall cells.
    free = 22 * 16
    one = np.array([[-2.4, 2.4]])
    assert coverage(one, TASK) == pytest.approx(1 / free)
    assert coverage(np.zeros((0, 2)), TASK) == 0.0


def test_episodes_end_at_a_terminal_or_where_the_next_row_does_not_continue():
    obs = np.array([[0.0], [1.0], [2.0], [10.0], [11.0], [12.0]])
    nxt = np.array([[1.0], [2.0], [3.0], [11.0], [12.0], [13.0]])   # row 2 -> reset to 10
    not_done = np.array([1, 1, 1, 1, 0, 1], np.float32)            # row 4: the goal
    ends = episode_ends({'obs': obs, 'next_obs': nxt, 'not_done': not_done})
    assert ends.tolist() == [2, 4, 5]
    ret, left = discounted_returns(np.array([0, 0, 1.0, 0, 1.0, 2.0]), ends, 0.5)
    assert ret.tolist() == [0.25, 0.5, 1.0, 0.5, 1.0, 2.0]
    assert left.tolist() == [2, 1, 0, 1, 0, 0]


def test_the_summary_keeps_runs_of_another_int_reward_scale_apart():
    from dexr_ros.reporting.maze_diagnosis import summary_table
    row = {'algorithm': 'dexr', 'intrinsic': 'disagreement', 'target': 'next_obs',
           'beta': 10000.0, 'hidden': [64, 64], 'steps': 100, 'coverage': 0.5,
           'goal_rewards': 0, 'phases': {}}
    rows = [{**row, 'seed': s, 'int_reward_scale': c, 'coverage': 0.1 if c == 1 else 0.9}
            for s in (0, 1) for c in (1.0, 0.01)]
    lines = summary_table(rows).splitlines()[2:]
    assert len(lines) == 2
    by_scale = {line.split(' | ')[4]: line.split(' | ')[9] for line in lines}
    assert by_scale == {'1': '0.10 [0.10, 0.10]', '0.01': '0.90 [0.90, 0.90]'}


def test_the_summary_keeps_runs_of_another_actor_update_apart_and_finds_new_late_cells():
    from dexr_ros.reporting.maze_diagnosis import late_new_cells, summary_table
    row = {'algorithm': 'dexr', 'intrinsic': 'disagreement', 'target': 'next_obs',
           'beta': 10000.0, 'hidden': [64, 64], 'steps': 100, 'coverage': 0.5,
           'goal_rewards': 0, 'phases': {}, 'int_reward_scale': 1.0}
    rows = [{**row, 'seed': s, 'actor': a} for s in (0, 1) for a in ('', 'qnorm-pen0.01')]
    lines = summary_table(rows).splitlines()[2:]
    assert sorted(line.split(' | ')[5] for line in lines) == ['-', 'qnorm-pen0.01']
    # Two free quarter cells early, the same two late plus a third: 1 new cell of 352.
    xy = np.array([[-2.4, 2.4], [-2.1, 2.4], [-2.4, 2.4], [-1.6, 2.4]])
    late = np.array([False, False, True, True])
    assert late_new_cells(xy, late, TASK) == pytest.approx(1 / (22 * 16))
    assert late_new_cells(xy[:3], late[:3], TASK) == 0.0


def test_the_diagnosis_page_is_its_source_filled_from_the_kept_data_and_types_no_number():
    """docs/maze-diagnosis.md is docs/results/maze-diagnosis.src.md with its tables, verdicts
    and references filled from the kept diagnosis JSON, so a re-run that changes a number
    changes the page (issues 39, 41, 46); and the source's prose types no result by hand."""
    from dexr_ros.reporting.diagnosis_page import PAGE, SOURCE, render
    from dexr_ros.reporting.prose import typed_numbers
    source = SOURCE.read_text()
    assert typed_numbers(source) == []
    assert PAGE.read_text() == render(source), \
        'stale: run python -m dexr_ros.reporting.diagnosis_page'


def test_the_scan_catches_each_kind_of_hand_typed_result_and_spares_names_and_settings():
    from dexr_ros.reporting.prose import typed_numbers
    typed = ('coverage 0.83 here', 'pays 4-12x less', 'in 95% of its steps', 'a gap of -3.8',
             'from 0.83-0.88', 'ranges 4-12 wide', 'at 3.8 [1.1, 5.7]', 'dQ/da 70x lower')
    for line in typed:
        assert typed_numbers(line), line
    spared = ('beta 10000, (64, 64) networks, 25k steps, seeds 0 1 2 (A.4.1, Fig. 4b)',
              'a 95% bootstrap interval', 'set `--actor-preact-penalty 0.01`',
              '{{diag diagnosis-64 td3 coverage}} on 2026-12-22', '![fig](results/a-0.5.png)',
              '<!-- table: x.json -->\n| 0.5 |\n<!-- end table -->')
    for line in spared:
        assert typed_numbers(line) == [], line

def _study_row(actor, seed, coverage, saturated, one_direction):
    return {'algorithm': 'dexr', 'beta': 10000.0, 'actor': actor, 'seed': seed,
            'coverage': coverage, 'goal_rewards': 0,
            'phases': {'int': {'actor_saturated': saturated,
                               'actor_one_direction': one_direction, 'actor_spread': 0.5}}}


def test_the_remedy_rule_passes_only_what_it_says_and_picks_by_its_order():
    from dexr_ros.reporting.remedy_study import judge, verdict_table
    rows = []
    for s in range(3):
        rows += [_study_row('', s, 0.30 + 0.01 * s, 1.0, 1.0),
                 # covers more but still frozen: fails on saturation
                 _study_row('pen0.1', s, 0.80, 0.9, 0.3),
                 # unfrozen but its coverage interval overlaps today's: fails
                 _study_row('invgrad', s, 0.31 + 0.01 * s, 0.1, 0.3),
                 # both pass, intervals overlap; the one on every actor wins though lower
                 _study_row('qnorm-pen0.01', s, 0.70 + 0.02 * s, 0.2, 0.4),
                 _study_row('qnorm-pen0.01-on-int', s, 0.72 + 0.02 * s, 0.2, 0.4)]
    out, winner = judge(rows)
    passes = {label: ok for label, _, ok in out}
    assert passes == {'': False, 'pen0.1': False, 'invgrad': False, 'qnorm-pen0.01': True,
                      'qnorm-pen0.01-on-int': True}
    assert winner == 'qnorm-pen0.01'
    assert 'Winner by the rule: **qnorm-pen0.01**' in verdict_table(rows)
    # Far apart, the higher coverage wins even if on int only.
    rows = [r for r in rows if r['actor'] != 'qnorm-pen0.01-on-int'] + [
        _study_row('invgrad-on-int', s, 0.95, 0.1, 0.2) for s in range(3)]
    assert judge(rows)[1] == 'invgrad-on-int'
    assert judge([r for r in rows if r['actor'] in ('', 'pen0.1')])[1] is None


def test_a_measure_separates_frozen_from_moving_runs_only_where_their_ranges_are_apart():
    from dexr_ros.reporting.remedy_study import separation_table
    def row(actor, seed, spread, saturated):
        r = _study_row(actor, seed, 0.5, saturated, 0.5)
        r.update(intrinsic='disagreement', target='next_obs', int_reward_scale=1.0)
        r['phases']['int'].update(actor_spread=spread, actor_tanh_slope=0.0, late_new_cells=0,
                                  at_bound=0.5, near_wall=0.5)
        return r
    rows = [row('', s, 0.0, 1.0) for s in range(3)] + \
        [row('pen1', s, 0.3 + 0.1 * s, 1.0 - s) for s in range(3)]
    table = {line.split(' | ')[0].lstrip('| '): line.rstrip(' |').rsplit('| ', 1)[-1]
             for line in separation_table(rows).splitlines()[2:]}
    assert table['explorer action spread'] == 'yes'
    assert table['explorer actor saturated'] == 'no'      # moving runs reach 1.00 too
    assert table['explorer tanh slope (median)'] == 'no'  # the same everywhere
