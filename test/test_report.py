"""The evidence report: bootstrap intervals, tables, the TD3 sanity claim and kept CSVs."""
import csv
import json

import numpy as np
import pytest
import yaml

from dexr_ros.reporting import report, stats


def test_bootstrap_interval_brackets_the_mean_and_narrows_with_seeds():
    rng = np.random.default_rng(1)
    few, many = rng.normal(100, 20, 5), rng.normal(100, 20, 80)
    m, lo, hi = stats.bootstrap_ci(few)
    assert lo < m < hi and m == few.mean()
    m2, lo2, hi2 = stats.bootstrap_ci(many)
    assert hi2 - lo2 < hi - lo
    assert stats.bootstrap_ci([3.0, 3.0, 3.0]) == (3.0, 3.0, 3.0)
    assert np.isnan(stats.bootstrap_ci([float('nan')])[0])


def test_one_seed_is_no_interval_and_decides_no_verdict():
    """A cell with one seed kept so far (its others still running) prints [x, x]: no verdict
    may read that as certain, whichever side of a comparison it stands on; five seeds that
    agree give the same [x, x] and do decide."""
    from dexr_ros.reporting.claims import _fails_row, equivalence, explained, interval_verdict
    one, five = stats.bootstrap_ci([1.0]), stats.bootstrap_ci([1.0] * 5)
    low = stats.bootstrap_ci([0.0, 0.1, 0.0, 0.2, 0.1])
    assert one == five == (1.0, 1.0, 1.0) and stats.one_value(one) and not stats.one_value(five)
    assert interval_verdict(five, low) == 'yes' and interval_verdict(low, five) == 'no'
    assert interval_verdict(one, low) == interval_verdict(low, one) == 'not shown'
    assert explained(one, {'td3': low}) == 'not shown: one seed only, no interval'
    assert explained(low, {'td3': one}, higher_is_better=False).endswith('(td3: one seed only)')
    assert equivalence(stats.bootstrap_ci([0.5]), 1.0).startswith('not shown: one paired seed')
    assert equivalence(stats.bootstrap_ci([0.5, 0.5]), 1.0).startswith('yes')
    zero = stats.bootstrap_ci([0.0])
    [(_, row)] = _fails_row('td3_fails', 'td3', None, 'PointMaze', {('td3', 0.0): {'final': zero}})
    assert 'not shown: one seed only' in row
    from dexr_ros.reporting.robustness import at_least, at_most, unpaired_difference
    assert at_most(stats.bootstrap_ci([5.0]), 10.0, 1).startswith('not shown')
    assert at_most(stats.bootstrap_ci([5.0, 5.0]), 10.0, 1).startswith('yes')
    assert at_least(unpaired_difference([5.0], [1.0, 2.0]), -1.0, 1).startswith('not shown')
    assert at_least(unpaired_difference([5.0, 5.0], [1.0, 2.0]), -1.0, 1).startswith('yes')
    import copy
    import pickle
    for clone in (copy.deepcopy(one), pickle.loads(pickle.dumps(one))):
        assert clone == one and stats.one_value(clone)


def _fake_run(root, algorithm, seed, finals):
    path = root / 'Hopper' / algorithm / f's{seed}'
    path.mkdir(parents=True)
    cfg = {'task': 'Hopper', 'seed': seed,
           'agent': {'algorithm': 'td3', 'beta': 0.0, 'intrinsic': {'model': 'disagreement'},
                     'td3': {'hidden': [256, 256]}},
           'truncation': {'truncation_p': 0.01, 'truncation_p_final': 0.01,
                          'truncation_decay': 1.0}}
    (path / 'config.yaml').write_text(yaml.safe_dump(cfg))
    (path / 'summary.json').write_text(json.dumps({'algorithm': algorithm, 'seed': seed}))
    with open(path / 'evaluations.csv', 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(['env_steps', 'mean_return', 'success_rate'])
        for i, v in enumerate(finals):
            w.writerow([(i + 1) * 5000, v, 'nan'])
    (path / 'checkpoint.pt').write_bytes(b'not kept')


def test_report_tables_claim_and_kept_data(tmp_path):
    root = tmp_path / 'evidence-td3'
    for s in range(5):
        _fake_run(root, 'td3', s, [100, 1000 + 10 * s])          # ours: ~1020
        _fake_run(root, 'sb3_td3', s, [100, 1000 + 20 * s])      # peer: 1000..1080
    docs = tmp_path / 'docs'
    assert report.main([str(root), '--out', str(docs)]) == 0
    page = (docs / 'results' / 'tables.md').read_text()
    assert '| Hopper | td3 | 5 | 1020.0 [' in page and '| Hopper | sb3_td3 | 5 | 1040.0 [' in page
    assert 'our td3 matches stable-baselines3 TD3 on Hopper' in page and '| yes:' in page
    kept = docs / 'results' / 'data' / 'evidence-td3' / 'Hopper' / 'td3' / 's0'
    assert (kept / 'evaluations.csv').is_file() and not (kept / 'checkpoint.pt').exists()
    assert (docs / 'results' / 'evidence-td3.png').stat().st_size > 1000
    # The whole page: the claims the runs answer, and the ones they do not, said plainly.
    report.main([str(root), '--out', str(docs), '--page', str(docs / 'results.md')])
    text = (docs / 'results.md').read_text()
    assert '| our td3 matches stable-baselines3 TD3 on Hopper' in text
    assert 'DEXR keeps its return as beta grows' in text and 'not shown: no runs' in text
    assert '](results/evidence-td3.png)' in text


def test_the_claim_fails_when_our_mean_is_outside_the_peers_interval(tmp_path):
    root = tmp_path / 'evidence-td3'
    for s in range(5):
        _fake_run(root, 'td3', s, [100, 400 + s])
        _fake_run(root, 'sb3_td3', s, [100, 1000 + 20 * s])
    report.main([str(root), '--out', str(tmp_path / 'docs')])
    assert '| no:' in (tmp_path / 'docs' / 'results' / 'tables.md').read_text()


def _run(task, algorithm, beta, seed, finals, q_gap=0.0, via_ros=False, precision='fp32'):
    """A finished run in memory: evaluations every 5k steps ending on `finals[-1]`."""
    from pathlib import Path
    from dexr_ros.reporting.runs import Run
    steps = np.arange(1, len(finals) + 1) * 5000.0
    key = 'success_rate' if task.startswith('PointMaze') else 'mean_return'
    evals = {'env_steps': steps, key: np.asarray(finals, float),
             'q_estimate': np.full(len(finals), 50.0 + q_gap),
             'discounted_return': np.full(len(finals), 50.0)}
    return Run(path=Path(f'/nonexistent/{task}/{algorithm}/{beta}/{seed}'), task=task,
               algorithm=algorithm, intrinsic='disagreement', beta=beta, seed=seed,
               truncation=(0.01, 0.001, 0.97), via_ros=via_ros, precision=precision,
               evals=evals)


def _beta_grid(drop):
    """dexr flat across betas; exp and derl lose drop[alg] per decade of beta."""
    runs = []
    for alg in ('dexr', 'exp', 'derl'):
        for i, beta in enumerate((1.0, 10.0, 100.0, 1000.0)):
            for s in range(5):
                final = 300 + 5 * s - drop[alg] * i
                runs.append(_run('Hopper', alg, beta, s, [100, final],
                                 q_gap=10 + 40 * i * (alg != 'dexr') + s))
    return runs


def test_beta_robustness_table_and_the_mean_over_betas_claims():
    """The drop rows (DEXR's own drop, DEXR loses less) are reporting/robustness.py's:
    test_claims_issue47.py."""
    from dexr_ros.reporting import claims as rc
    text, claims = rc.beta_robustness(_beta_grid({'dexr': 0, 'exp': 80, 'derl': 40}))
    assert 'Hopper, 10k steps, (256, 256) nets: robustness to beta' in text
    # dexr: mean over betas 310, no spread; exp: 310 - 120 = 190 on average, drop 240.
    assert '| dexr | 5 | 310.0 [' in text and '| exp | 5 | 190.0 [' in text
    assert '| 240.0 [240.0, 240.0] |' in text
    [(mean_key, mean_row), (evals_key, evals_row)] = claims
    # Averaged over betas dexr (310) is above exp (190) and derl (250), intervals apart.
    assert mean_key == 'beta_mean' and 'dexr 310 [' in mean_row and 'derl 250 [' in mean_row
    assert mean_row.endswith('| yes: its interval lies beyond every other |')
    assert evals_key == 'beta_mean_evals' and '(Hopper, 10k steps, (256, 256) nets, mean over ' \
        'evaluations) |' in evals_row and 'mean over evaluations averaged over betas' in evals_row
    _, [(_, mean_row), _] = rc.beta_robustness(_beta_grid({'dexr': 80, 'exp': 0, 'derl': 0}))
    assert mean_row.startswith('| DEXR returns more than derl and exp over the range')
    assert mean_row.endswith("| no: derl and exp's mean is higher, the intervals apart |")
    _, [(_, mean_row), _] = rc.beta_robustness(_beta_grid({'dexr': 0, 'exp': 1, 'derl': 1}))
    assert '| not shown: the intervals overlap (derl, exp) |' in mean_row


def test_eipo_on_locomotion_is_a_claim_beside_dexrs_mean_over_betas():
    from dexr_ros.reporting import claims as rc
    grid = _beta_grid({'dexr': 0, 'exp': 80, 'derl': 40})     # dexr's mean over betas: 310
    _, claims = rc.beta_robustness(grid)
    assert 'eipo' not in dict(claims)                          # no EIPO runs: no row
    for eipo_final, verdict in ((700, "no: eipo (beta 1, raw switch)'s mean is higher, the intervals apart"),
                                (100, 'yes: its interval lies beyond every other')):
        eipo = [_run('Hopper', 'eipo', 1.0, s, [100, eipo_final + s]) for s in range(5)]
        row = dict(rc.beta_robustness(grid + eipo)[1])['eipo']
        assert row.startswith('| DEXR returns more than EIPO (Hopper, 10k steps, (256, 256) '
                              'nets, raw switch) | Fig. 8 | final return: dexr averaged over '
                              'betas 310 [')
        assert f'eipo (beta 1, raw switch) {eipo_final + 2} [' in row
        assert row.endswith(f'| {verdict} |')
    # EIPO under the official (normalised) switch too: a claim of its own, naming its rule.
    import dataclasses
    official = [dataclasses.replace(_run('Hopper', 'eipo', 1.0, s, [100, 700 + s]),
                                    eipo_switch='normalised') for s in range(5)]
    rows = [r for k, r in rc.beta_robustness(grid + eipo + official)[1] if k == 'eipo']
    assert len(rows) == 2 and 'normalised switch) | Fig. 8' in rows[0]
    assert rows[0].endswith("| no: eipo (beta 1, normalised switch)'s mean is higher, the "
                            'intervals apart |')
    assert rows[1].endswith('| yes: its interval lies beyond every other |')


def test_the_curves_get_a_panel_per_beta_with_the_cells_that_have_none_in_each(tmp_path):
    from dexr_ros.reporting.report import cells, curves, panel_cells, panel_rows
    maze, hop = 'PointMaze-MediumUMaze', 'Hopper'
    runs = [_run(maze, 'td3', 0.0, 0, [0, 1]), _run(maze, 'eipo', 1.0, 0, [0, 1])]
    runs += [_run(maze, alg, b, 0, [0, 1]) for alg in ('dexr', 'exp') for b in (1.0, 10000.0)]
    runs += [_run(hop, 'dexr', b, 0, [1, 2]) for b in (1.0, 10.0, 100.0)]
    groups = cells(runs)
    assert panel_rows(groups) == [('Hopper', [1.0, 10.0]), ('Hopper', [100.0]),
                                  (maze, [1.0, 10000.0])]
    far = sorted(rs[0].algorithm for _, rs in panel_cells(groups, maze, 10000.0))
    assert far == ['dexr', 'eipo', 'exp', 'td3']      # td3 and EIPO beside every beta
    assert [rs[0].beta for _, rs in panel_cells(groups, hop, 10.0)] == [10.0]
    assert curves(groups, tmp_path / 'c.png', 'grid').stat().st_size > 0


def test_cells_of_other_network_sizes_are_never_pooled():
    import dataclasses
    from dexr_ros.reporting import claims as rc
    runs = _beta_grid({'dexr': 0, 'exp': 80, 'derl': 40})
    small = [dataclasses.replace(r, hidden=(64, 64)) for r in _beta_grid({'dexr': 80, 'exp': 0,
                                                                           'derl': 0})]
    text, claims = rc.beta_robustness(runs + small)
    assert 'Hopper, 10k steps, (64, 64) nets: robustness' in text
    assert 'Hopper, 10k steps, (256, 256) nets: robustness' in text
    from dexr_ros.reporting.robustness import robustness
    exp_rows = [row for key, row in robustness(runs + small)[1]
                if key == 'beta_less' and 'than Exp' in row]
    [big] = [r for r in exp_rows if '(Hopper, 10k steps, (256, 256) nets)' in r]
    [little] = [r for r in exp_rows if '(Hopper, 10k steps, (64, 64) nets)' in r]
    assert big.endswith('| yes: its interval lies beyond every other |')
    assert little.endswith("| no: exp's drop is lower, the intervals apart |")


def test_exp_that_swings_between_evaluations_is_unstable_and_one_that_never_solves_fails():
    """A.2.1's Exp rows: at its smallest beta, its success from one evaluation to the next
    over the second half (the first half is not counted) against dexr's at the same beta; at
    its largest, failing where no seed's last evaluation reached the goal."""
    from dexr_ros.reporting import claims as rc
    task = 'PointMaze-MediumUMaze'
    steady = [_run(task, 'dexr', 1.0, s, [1, 0, 1, 0, 0.4, 0.6, 0.8, 0.8, 1.0]) for s in range(5)]
    swings = [_run(task, 'exp', 1.0, s, [0, 0, 0, 0, 1.0, 0.2, 1.0, 0.4 + 0.1 * s, 1.0])
              for s in range(5)]
    never = [_run(task, 'exp', 10000.0, s, [0, 0.2] + [0.0] * 7) for s in range(5)]
    rows = {(k, ', beta 1)' in r): r for k, r in rc.maze_results(steady + swings + never)[1]}
    unstable = rows['exp_unstable', True]
    assert 'exp 0.60 [' in unstable and 'vs dexr 0.15 [0.15, 0.15]' in unstable
    assert unstable.endswith("| yes: exp's interval lies above dexr's |")
    # Unstable at the small beta, failing at the large one: one row each.
    assert ('exp_unstable', False) not in rows and ('exp_fails', True) not in rows
    assert rows['exp_fails', False].endswith(
        '| yes: no seed reached the goal at its last evaluation |')
    alone = {k: r for k, r in rc.maze_results(steady + swings)[1]}
    assert alone['exp_fails'].endswith('| no: its interval lies above 0 |')


def test_maze_and_ros_twin_claims():
    from dexr_ros.reporting import claims as rc
    task = 'PointMaze-MediumUMaze'
    runs = [_run(task, 'td3', 0.0, s, [0, 0.2]) for s in range(5)]
    runs += [_run(task, 'dexr', 1.0, s, [0, 0.8 + 0.04 * s]) for s in range(5)]
    runs += [_run(task, 'exp', 1.0, s, [0, 0.2 + 0.1 * (s % 2)]) for s in range(5)]
    runs += [_run(task, 'dexr', 1.0, s, [0, 0.8 + 0.05 * s], via_ros=True) for s in range(3)]
    text, claims = rc.maze_results(runs)
    assert '| dexr | 1 | 5 | 0.88 [' in text and '| td3 | - | 5 | 0.20 [' in text
    rows = dict((key, row) for key, row in claims)
    assert rows['maze'].endswith('| yes: its interval lies beyond every other |')
    # The claim names the cells it was compared with (no derl or eipo runs here).
    assert rows['maze'].startswith('| DEXR solves the sparse maze more often than exp and td3 (')
    assert 'coverage' not in rows          # no visits recorded: no claim (the page says so)
    # Fig. 4b: ext's evaluations against the exploitation actors of Exp (and DeRL: none here).
    assert rows['exploit'].startswith("| ext's exploitation reaches the goal more often than "
                                      "exp's (")
    assert rows['exploit'].endswith('| yes: its interval lies beyond every other |')
    # A.2.1: td3 that reached the goal at its last evaluation did not fail; one that never did
    assert rows['td3_fails'].endswith('| no: its interval lies above 0 |')
    zero = [_run(task, 'td3', 0.0, s, [0, 0.0]) for s in range(5)]
    [failed] = [r for k, r in rc.maze_results(zero + runs[5:])[1] if k == 'td3_fails']
    assert failed.startswith(f'| td3 fails ({task}, ') and 'td3 0.00 [0.00, 0.00]' in failed
    assert failed.endswith('| yes: no seed reached the goal at its last evaluation |')
    # Exp, at its one beta here, reached the goal: it did not fail; its success swung less
    # than dexr's single jump to 0.8.
    assert rows['exp_fails'].startswith(f'| exp fails ({task}, ') and ', beta 1) |' in \
        rows['exp_fails'] and rows['exp_fails'].endswith('| no: its interval lies above 0 |')
    assert rows['exp_unstable'].endswith("| no: exp's interval lies below dexr's |")
    # EIPO, at its own beta 1, stands beside dexr at beta 10000 and is named with its beta.
    eipo = [_run(task, 'eipo', 1.0, s, [0, 1.0]) for s in range(5)]
    far = [_run(task, 'dexr', 10000.0, s, [0, 0.0]) for s in range(5)]
    _, more = rc.maze_results(runs + eipo + far)
    [at_far] = [row for key, row in more if key == 'maze' and 'beta 10000)' in row]
    assert 'more often than eipo (raw switch, beta 1) and td3' in at_far
    assert 'eipo (raw switch, beta 1) 1.00 [' in at_far
    [at_one] = [row for key, row in more if key == 'maze' and ', beta 1) |' in row]
    assert 'more often than eipo (raw switch), exp and td3' in at_one
    ros_text, [(key, row)] = rc.ros_twin(runs)
    assert key == 'ros' and '| yes: the difference 0.01 [' in row and 'inside +-0.20 |' in row
    assert '| ROS graph | 3 | 0.85 [' in ros_text and '| in-process | 3 | 0.84 [' in ros_text
    assert ros_text.count('| - |') == 2       # no visits recorded: no coverage, said as '-'
    # A graph that learned nothing is told apart from its twin.
    broken = [r for r in runs if not r.via_ros] + [
        _run(task, 'dexr', 1.0, s, [0, 0.0]) for s in range(3)]
    for r in broken[-3:]:
        r.via_ros = True
    _, [(_, row)] = rc.ros_twin(broken)
    assert '| no: the difference -0.84 [' in row and 'beyond +-0.20 |' in row
    # Graph seeds that spread more than the margin allows: neither shown.
    wide = [r for r in runs if not r.via_ros] + [
        _run(task, 'dexr', 1.0, s, [0, (0.3, 0.84, 1.0)[s]]) for s in range(3)]
    for r in wide[-3:]:
        r.via_ros = True
    _, [(_, row)] = rc.ros_twin(wide)
    assert '| not shown: the difference' in row and 'reaches beyond +-0.20 |' in row


def test_bf16_beside_fp32_claim_and_bf16_runs_stay_out_of_the_other_claims():
    from dexr_ros.reporting import claims as rc
    fp32 = [_run('Hopper', 'dexr', 1.0, s, [100, 300 + 10 * s]) for s in range(3)]
    same = [_run('Hopper', 'dexr', 1.0, s, [100, 305 + 10 * s], precision='bf16')
            for s in range(3)]
    text, [(key, row)] = rc.precision_comparison(fp32 + same)
    assert key == 'precision' and '| yes: final, the difference 5.0 [5.0, 5.0] lies inside ' \
        '+-31.0; over evaluations, the difference 5.0 [5.0, 5.0] lies inside +-31.0 |' in row
    assert '| fp32 | 3 | 310.0 [' in text and '| bf16 | 3 | 315.0 [' in text
    worse = [_run('Hopper', 'dexr', 1.0, s, [100, 150 + 10 * s], precision='bf16')
             for s in range(3)]
    _, [(_, row)] = rc.precision_comparison(fp32 + worse)
    assert '| no: final, the difference -150.0 [-150.0, -150.0] lies beyond +-31.0;' in row
    # The same final return after a run spent lower: the means over evaluations separate.
    steady = [_run('Hopper', 'dexr', 1.0, s, [100, 300, 300 + 10 * s]) for s in range(3)]
    late = [_run('Hopper', 'dexr', 1.0, s, [100, 150, 305 + 10 * s], precision='bf16')
            for s in range(3)]
    _, [(_, row)] = rc.precision_comparison(steady + late)
    assert '| no: final, the difference 5.0 [5.0, 5.0] lies inside +-31.0; over evaluations, ' \
        'the difference -72.5 [-72.5, -72.5] lies beyond +-31.0 |' in row
    # Without an fp32 twin (other seeds) there is nothing to compare.
    assert rc.precision_comparison([_run('Hopper', 'dexr', 1.0, 7, [1, 2], precision='bf16')]
                                   + fp32) == ('', [])
    # fp32 runs of the same task, seeds and budget at other widths (another grid) are no twin.
    from dataclasses import replace
    narrow = [replace(r, hidden=(64, 64), evals={**r.evals, 'mean_return': r.evals[
        'mean_return'] * 0 + 1.0}) for r in fp32]
    _, [(_, row)] = rc.precision_comparison(fp32 + narrow + same)
    assert '(n=3, 3)' in row and 'fp32 310.0 [' in row and 'over evaluations bf16 ' in row
    # bf16 runs that collapse with beta do not leak into the beta claims of the fp32 grid.
    grid = _beta_grid({'dexr': 0, 'exp': 80, 'derl': 40})
    lossy = [_run(r.task, r.algorithm, r.beta, r.seed, [100, -500 * r.beta], precision='bf16')
             for r in grid if r.algorithm == 'dexr']
    assert rc.beta_robustness(grid + lossy) == rc.beta_robustness(grid)


def test_the_ros_twin_table_sets_the_graphs_coverage_beside_the_in_process_one(tmp_path):
    import json
    from dexr_ros.reporting import claims as rc
    task = 'PointMaze-MediumUMaze'
    runs = []
    for via_ros, share in ((True, 0.5), (False, 0.7)):
        for s in range(3):
            r = _run(task, 'dexr', 1.0, s, [0, 0.2], via_ros=via_ros)
            r.path = tmp_path / f'{via_ros}-{s}'
            r.path.mkdir()
            (r.path / 'coverage.json').write_text(json.dumps(
                {'share': share + 0.01 * s, 'goal_hits': 0, 'episodes': 10}))
            runs.append(r)
    text, [(_, row)] = rc.ros_twin(runs)
    assert '; coverage: graph 0.51 [' in row
    assert '| ROS graph | 3 | 0.20 [0.20, 0.20] | 0.20 [0.20, 0.20] | 0.51 [' in text
    assert '| in-process | 3 | 0.20 [0.20, 0.20] | 0.20 [0.20, 0.20] | 0.71 [' in text


def test_the_beta_figure_has_a_panel_per_task_budget_and_network_size(tmp_path, monkeypatch):
    import dataclasses
    from dexr_ros.reporting import claims as rc
    runs = _beta_grid({'dexr': 0, 'exp': 80, 'derl': 40})
    longer = []
    for r in _beta_grid({'dexr': 0, 'exp': 0, 'derl': 0}):
        evals = dict(r.evals, env_steps=r.evals['env_steps'] * 2)      # a 20k-step grid
        longer.append(dataclasses.replace(r, evals=evals))
    # td3 has no beta: a level line in its own setting's panel, never a panel of its own.
    td3 = [_run('Hopper', 'td3', 0.0, s, [100, 400 + s]) for s in range(5)]
    seen = {}

    def keep(fig, path, layout=True):
        axes = [ax for ax in fig.axes if ax.get_visible()]
        seen['titles'] = [ax.get_title() for ax in axes]
        seen['levels'] = [[line.get_ydata()[0] for line in ax.get_lines()
                           if line.get_label() == 'td3 (no beta)'] for ax in axes]
        return path
    monkeypatch.setattr(rc, 'save_figure', keep)
    rc.beta_figure(runs + longer + td3, tmp_path / 'beta.png')
    assert seen['titles'] == ['Hopper\n10k steps, (256, 256) nets',
                              'Hopper\n20k steps, (256, 256) nets']
    assert seen['levels'] == [[402.0], []]


def test_the_page_redraws_from_its_kept_data_into_the_same_docs(tmp_path):
    root = tmp_path / 'runs' / 'evidence-td3'
    for s in range(5):
        _fake_run(root, 'td3', s, [100, 1000 + 10 * s])
        _fake_run(root, 'sb3_td3', s, [100, 1000 + 20 * s])
    (root / 'grid.yaml').write_text('seeds: [0, 1, 2, 3, 4]\n')
    docs = tmp_path / 'docs'
    assert report.main([str(root), '--out', str(docs), '--page', str(docs / 'results.md')]) == 0
    tables = (docs / 'results' / 'tables.md').read_text()
    page = (docs / 'results.md').read_text()
    # Without the run directories: the kept CSVs are the roots, and the docs are where they live.
    kept = docs / 'results' / 'data' / 'evidence-td3'
    assert report.main([str(kept), '--out', str(docs), '--page', str(docs / 'results.md')]) == 0
    assert (docs / 'results' / 'tables.md').read_text() == tables
    assert (docs / 'results.md').read_text() == page
    assert (kept / 'grid.yaml').read_text() == 'seeds: [0, 1, 2, 3, 4]\n'
    assert (kept / 'Hopper' / 'td3' / 's4' / 'evaluations.csv').is_file()


def test_the_mean_over_evaluations_is_a_claim_of_its_own():
    # Level at the end, DEXR ahead on the way (its mid-run evaluation is higher): the final
    # return cannot tell them apart, the mean over evaluations does.
    from dexr_ros.reporting import claims as rc
    runs = [_run('Hopper', alg, beta, s, [100, 300 + 100 * (alg == 'dexr') + s, 400 + 5 * s])
            for alg in ('dexr', 'exp') for beta in (1.0, 1000.0) for s in range(5)]
    rows = dict(rc.beta_robustness(runs)[1])
    assert "| not shown: the intervals overlap (exp) |" in rows['beta_mean']
    assert 'dexr 406 [' in rows['beta_mean_evals'] and 'exp 356 [' in rows['beta_mean_evals']
    assert rows['beta_mean_evals'].endswith('| yes: its interval lies beyond every other |')


def test_every_dexr_cell_shows_the_share_of_learning_steps_int_acted(tmp_path):
    """From episodes.csv, the warm-up left out: a reader sees whether the switch was active."""
    root = tmp_path / 'evidence-beta'
    for s in range(2):
        _fake_run(root, 'dexr', s, [100, 200])
        path = root / 'Hopper' / 'dexr' / f's{s}'
        cfg = yaml.safe_load((path / 'config.yaml').read_text())
        cfg['agent']['algorithm'], cfg['start_steps'] = 'dexr', 100
        (path / 'config.yaml').write_text(yaml.safe_dump(cfg))
        with open(path / 'episodes.csv', 'w', newline='') as f:
            w = csv.writer(f)
            w.writerow(['env_steps', 'length', 'ext_steps'])
            w.writerow([100, 100, 100])          # the warm-up: not counted
            w.writerow([150, 50, 10])            # int acted 40 of 50
            w.writerow([200, 50, 50 - 10 * s])   # s0: 0 of 50, s1: 10 of 50
    report.main([str(root), '--out', str(tmp_path / 'docs')])
    page = (tmp_path / 'docs' / 'results' / 'tables.md').read_text()
    row = next(line for line in page.splitlines() if line.startswith('| Hopper | dexr'))
    assert '| 45% |' in row          # s0 40%, s1 50%
    # The page keeps the long logs gzipped, and reads them back the same.
    kept = tmp_path / 'docs' / 'results' / 'data' / 'evidence-beta'
    assert (kept / 'Hopper' / 'dexr' / 's0' / 'episodes.csv.gz').is_file()
    assert not (kept / 'Hopper' / 'dexr' / 's0' / 'episodes.csv').exists()
    report.main([str(kept), '--out', str(tmp_path / 'again')])
    assert (tmp_path / 'again' / 'results' / 'tables.md').read_text() == page


def test_the_page_says_which_cpu_each_grid_ran_on(tmp_path):
    root = tmp_path / 'evidence-td3'
    for s in range(3):
        _fake_run(root, 'td3', s, [100, 200])
    meta = root / 'Hopper' / 'td3' / 's0' / 'summary.json'
    meta.write_text(json.dumps({**json.loads(meta.read_text()), 'cpu': 'Xeon, 2 cores, AMX bf16'}))
    # A run that recorded its host itself (host.json, issue 41) and was resumed on another.
    from dexr_ros.records.runio import record_host
    record_host(root / 'Hopper' / 'td3' / 's1')
    record_host(root / 'Hopper' / 'td3' / 's1', resume=True)
    from dexr_ros.records.host import cpu_description
    report.main([str(root), '--out', str(tmp_path / 'docs')])
    page = (tmp_path / 'docs' / 'results' / 'tables.md').read_text()
    assert f'{cpu_description()} (1 runs)' in page and 'no host record (the run predates them) (1 runs).' in page
    assert 'Xeon, 2 cores, AMX bf16 (1 runs)' in page
    # The kept data carries the run's own record, so a redraw from it says the same.
    kept = tmp_path / 'docs' / 'results' / 'data' / 'evidence-td3' / 'Hopper' / 'td3' / 's1'
    assert (kept / 'host.json').is_file()


def test_cpu_description_names_the_model_and_its_matrix_units(tmp_path):
    from dexr_ros.records.host import cpu_description
    info = tmp_path / 'cpuinfo'
    info.write_text('processor\t: 0\nmodel name\t: AMD EPYC 9B14\nflags\t\t: fpu avx2 avx512f '
                    'avx512_bf16\n\nprocessor\t: 1\nmodel name\t: AMD EPYC 9B14\n')
    assert cpu_description(info).startswith('AMD EPYC 9B14, ')
    assert cpu_description(info).endswith(', AVX-512 BF16')


def test_a_maze_grid_of_eipo_alone_draws_its_figures(tmp_path):
    """evidence-eipo-switch crashed drawing the maze rollouts of no TD3-family actor."""
    from dexr_ros.reporting import figures
    eipo = [_run('PointMaze-MediumUMaze', 'eipo', 1.0, s, [0, 1.0]) for s in range(2)]
    assert figures.exploitation_rollouts(eipo, tmp_path) == []


def test_the_whole_results_page_and_every_figure_redraw_from_the_kept_data(tmp_path):
    """docs/results.md, its tables and every figure are what the report makes of
    docs/results/data today, byte for byte: a stale sentence of the generated part, a stale
    figure or a kept CSV changed without redrawing fails here (issue 41)."""
    import re
    from pathlib import Path
    repo = Path(__file__).resolve().parents[1]
    docs = repo / 'docs'
    page = (docs / 'results.md').read_text()
    roots = re.search(r'python -m dexr_ros\.report ((?:runs/\S+ )+)--page', page).group(1).split()
    kept = [str(docs / 'results' / 'data' / Path(r).name) for r in roots]
    out = tmp_path / 'docs'
    assert report.main([*kept, '--out', str(out), '--page', str(out / 'results.md'),
                        '--note', str(docs / 'results' / 'notes.md')]) == 0
    assert (out / 'results.md').read_text() == page, \
        'docs/results.md is stale: redraw it with the command at its top'
    assert (out / 'results' / 'tables.md').read_text() == (docs / 'results' / 'tables.md') \
        .read_text()
    drawn = sorted(p.name for p in (out / 'results').glob('*.png'))
    shown = sorted(set(re.findall(r'\]\(results/([^/)]+\.png)\)', page)))
    assert shown and set(shown) <= set(drawn)
    for name in drawn:
        assert (out / 'results' / name).read_bytes() == (docs / 'results' / name).read_bytes(), \
            f'docs/results/{name} is stale'


RESULTS_SOURCES = ('docs/results/notes.md', 'docs/results/maze-diagnosis.src.md', 'docs/lsvi.md')


@pytest.mark.parametrize('source', RESULTS_SOURCES)
def test_every_results_source_quotes_results_only_through_references(source):
    """No result typed by hand in the prose of a results page's source (decimals, shares,
    ratios, ranges, intervals; reporting/prose.py says what counts): it would go stale when a
    cell is re-run; references are filled from the kept data (issues 41, 46, 47). Settings are
    in code spans."""
    from pathlib import Path
    from dexr_ros.reporting.prose import typed_numbers
    text = (Path(__file__).resolve().parents[1] / source).read_text()
    assert typed_numbers(text) == [], f'{source}: results typed by hand'


def test_a_reference_to_a_cell_the_data_does_not_hold_is_refused_not_printed_as_is():
    with pytest.raises(ValueError, match='no root given holds cell g/t/c'):
        report.fill_references('{{final g/t/c}}', {})
    with pytest.raises(ValueError, match='does not know'):
        report.fill_references('{{median g/t/c}}', {})


def test_a_study_of_p_answers_fig_10_with_three_verdicts_and_is_told_apart():
    """Fig. 10 (issue 41): a grid that varies DEXR's schedule is a study of p (kept out of the
    other questions' cells); per beta, every schedule's final against the paper's own, paired
    by seed, inside the margin (yes), beyond it (no), or neither (not shown)."""
    from dataclasses import replace
    from dexr_ros.reporting import schedule_claims as sc
    paper, flat = (0.01, 0.001, 10000), (0.1, 0.1, 0)      # (budget 10k, no warm-up here)

    def study(offset):
        return [replace(_run('Hopper', 'dexr', 1.0, s, [100, 300 + 5 * s
                                                        + (offset(s) if sch == flat else 0)]),
                        truncation=sch) for sch in (paper, flat) for s in range(5)]
    exp = [_run('Hopper', 'exp', 1.0, s, [100, 200]) for s in range(5)]
    same = study(lambda s: 0)
    assert sc.schedule_study(same + exp) == same and sc.schedule_study(same[:5] + exp) == []
    text, rows = sc.schedule_sensitivity(same, exp)
    rows = dict(rows)
    assert set(rows) == {'schedule', 'schedule_exp'}
    row = rows['schedule']
    assert row.endswith('| yes: every difference lies inside the margin |')
    assert rows['schedule_exp'].endswith("| yes: every schedule's interval lies above Exp's |")
    _, level = sc.schedule_sensitivity(same, [
        _run('Hopper', 'exp', 1.0, s, [100, 300 + 5 * s]) for s in range(5)])
    assert dict(level)['schedule_exp'].endswith("| not shown: a schedule's interval overlaps "
                                                "Exp's |")
    assert "paper's schedule's (0.01 -> 0.001 over 10k, 310 [" in row and '0.1: 0 [0, 0]' in row
    assert '| 1 | 0.01 -> 0.001 over 10k | 5 | 310.0 [' in text
    assert '| 1 | exp (no switch) | 5 | 200.0 [200.0, 200.0] |' in text
    far = dict(sc.schedule_sensitivity(study(lambda s: 100), exp)[1])['schedule']
    assert far.endswith('| no: a difference lies beyond the margin |')
    noisy = dict(sc.schedule_sensitivity(study(lambda s: (-1) ** s * 80), exp)[1])['schedule']
    assert noisy.endswith('| not shown: a difference reaches beyond the margin |')


def test_maze_figures_draw_each_actor_update_apart(tmp_path):
    """Fig. 4a's visitation per actor update (issue 46): a remedy's runs get their own figure
    and never stand in for the paper's update in its figure."""
    import numpy as np
    from dexr_ros.reporting import figures
    from dexr_ros.reporting.runs import Run
    runs = []
    for alg, actor, x in (('dexr', '', -2.0), ('td3', '', -2.0), ('dexr', 'qnorm-pen0.01', 2.0)):
        path = tmp_path / f'{alg}-{actor or "paper"}'
        path.mkdir()
        np.savez(path / 'visits.npz', xy=np.full((50, 2), x, np.float32))
        runs.append(Run(path, 'PointMaze-MediumUMaze', alg, 'disagreement', 10000.0, 0,
                        (0.01, 0.01), actor=actor))
    (tmp_path / 'figs').mkdir()
    paths = figures.visitation_heatmaps(runs, tmp_path / 'figs')
    assert sorted(p.name for p in paths) == [
        'visitation_PointMaze-MediumUMaze.png',
        'visitation_PointMaze-MediumUMaze_qnorm-pen0.01.png']
    assert [(s, [r.algorithm for r in g]) for s, _, g in figures.by_actor_update(runs)] == [
        ('', ['dexr', 'td3']), ('_qnorm-pen0.01', ['dexr'])]


def test_a_cell_run_again_with_the_s_prime_model_is_not_pooled_with_its_older_runs():
    import dataclasses
    from dexr_ros.reporting.runs import current_models
    task = 'PointMaze-MediumUMaze'
    old = [dataclasses.replace(_run(task, 'dexr', 1.0, s, [0, 0.0]), intrinsic_target='delta')
           for s in range(3)]
    new = [_run(task, 'dexr', 1.0, s, [0, 1.0]) for s in range(3)]
    only_old = [dataclasses.replace(_run(task, 'exp', 1.0, s, [0, 0.2]),
                                    intrinsic_target='delta') for s in range(3)]
    td3 = [dataclasses.replace(_run(task, 'td3', 0.0, s, [0, 0.4]), intrinsic_target='delta')
           for s in range(3)]
    longer = [dataclasses.replace(_run(task, 'dexr', 1.0, s, [0, 0, 0.5]),
                                  intrinsic_target='delta') for s in range(3)]   # 15k: its own
    kept, gone = current_models(old + new + only_old + td3 + longer)
    assert gone == old
    assert kept == new + only_old + td3 + longer


def test_a_note_counts_the_goal_episodes_and_those_ext_reached_without_the_handover(tmp_path):
    """{{goals CELL}}: a maze's training episodes after the warm-up that reached the goal, per
    seed; {{goals-ext CELL}}: only those with no handover to int (issue 46: who found the goal)."""
    from dexr_ros.reporting.runs import Run
    runs = []
    for s, rows in enumerate(([(1, 0), (1, 1), (0, 1)], [(1, 0), (1, 0), (1, 1), (0, 0)])):
        path = tmp_path / f's{s}'
        path.mkdir()
        with open(path / 'episodes.csv', 'w', newline='') as f:
            w = csv.writer(f)
            w.writerow(['env_steps', 'length', 'success', 'ext_steps', 'switched'])
            w.writerow([100, 100, 1, 100, 0])    # the random warm-up's goal: not counted
            w.writerows([200 + i, 10, success, 5, switched] for i, (success, switched)
                        in enumerate(rows))
        runs.append(Run(tmp_path / f's{s}', 'PointMaze-MediumUMaze', 'dexr', 'disagreement',
                        1.0, s, (), start_steps=100))
    assert [r.goal_episodes() for r in runs] == [2, 3]
    assert [r.goal_episodes(by_ext=True) for r in runs] == [1, 2]
    cells = {'g/PointMaze-MediumUMaze/dexr': runs}
    assert report.fill_references('{{goals g/PointMaze-MediumUMaze/dexr}}', cells) \
        .startswith('2 [')        # mean 2.5, printed with no decimals
    assert report.fill_references('{{goals-ext g/PointMaze-MediumUMaze/dexr}}', cells) \
        .startswith('2 [')
    assert np.isnan(Run(tmp_path / 'none', 'PointMaze-MediumUMaze', 'dexr', 'disagreement',
                        1.0, 0, ()).goal_episodes())


def test_a_maze_table_prints_success_per_seed_with_two_decimals_not_rounded_to_0_or_1():
    """0.4 and 0.6 are not 0 and 1: a maze cell's success is a rate (a return keeps none)."""
    maze = [_run('PointMaze-MediumMaze', 'exp', 10000.0, s, [0.0, f])
            for s, f in enumerate((0.0, 0.4, 0.6))]
    row = report.table({('PointMaze-MediumMaze', 'exp'): maze}, 'g').splitlines()[-1]
    assert row.endswith('| s0 0.00, s1 0.40, s2 0.60 |') and '| 0.33 [' in row
    hopper = [_run('Hopper', 'td3', 0.0, s, [100.0, f]) for s, f in enumerate((310.4, 320.6))]
    row = report.table({('Hopper', 'td3'): hopper}, 'g').splitlines()[-1]
    assert row.endswith('| s0 310, s1 321 |') and '| 315.5 [' in row


def test_curves_label_steps_in_thousands_and_keep_a_success_rate_on_0_to_1(tmp_path,
                                                                          monkeypatch):
    """Six-digit step labels ran into each other in a narrow panel; a maze where every seed
    stayed at 0 was drawn on -0.04..0.04."""
    assert [report._thousands(v, None) for v in (0, 20000, 150000, 2500)] == \
        ['0', '20k', '150k', '2.5k']
    maze = [_run('PointMaze-LargeMaze', 'td3', 0.0, s, [0.0, 0.0, 0.0]) for s in range(2)]
    limits, save = [], report.save_figure

    def keep(fig, path, **kw):
        limits.extend(ax.get_ylim() for ax in fig.axes if ax.get_title())
        return save(fig, path, **kw)
    monkeypatch.setattr(report, 'save_figure', keep)
    report.curves({('PointMaze-LargeMaze', 'td3'): maze}, tmp_path / 'c.png', 'g')
    assert limits == [(-0.05, 1.05)]
