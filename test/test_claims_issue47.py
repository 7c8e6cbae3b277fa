"""Issue 47's verdict rows on small synthetic runs: Fig. 9 by the size of the Q error and the
Bellman error (reporting/q_accuracy.py), DEXR's own drop and "favourable or comparable"
(reporting/robustness.py), margins on each task's own scale (reporting/scales.py)."""
from pathlib import Path

import numpy as np

from dexr_ros.reporting.runs import Run


def _run(task, algorithm, beta, seed, finals, q=None, g=50.0, loss=None, hidden=(64, 64)):
    """A finished run in memory: evaluations every 5k steps ending on finals[-1]; Q estimate
    q (default g: no error) against the realised discounted return g; train.csv's critic
    loss `loss` (per 1000-update window) in the column the algorithm logs."""
    steps = np.arange(1, len(finals) + 1) * 5000.0
    key = 'success_rate' if task.startswith('PointMaze') else 'mean_return'
    evals = {'env_steps': steps, key: np.asarray(finals, float),
             'q_estimate': np.full(len(finals), g if q is None else q, float),
             'discounted_return': np.full(len(finals), g, float)}
    train = {}
    if loss is not None:
        column = 'int/critic_loss' if algorithm == 'exp' else 'ext/critic_loss'
        train = {'env_steps': np.arange(1, 6) * 1000.0, column: np.full(5, float(loss))}
    return Run(path=Path(f'/nonexistent/{task}/{algorithm}/{beta}/{seed}'), task=task,
               algorithm=algorithm, intrinsic='disagreement', beta=beta, seed=seed,
               truncation=(0.01, 0.001, 0.97), hidden=hidden, evals=evals, train=train)


def _fig9(dexr_q, derl_q, dexr_loss=2.0, derl_loss=50.0):
    """dexr and derl at betas 1 and 1000, 5 seeds; G = 100 everywhere (S = 100); each seed's
    Q is q(seed)."""
    return [_run('Hopper', alg, beta, s, [100, 300], q=q(s), g=100.0, loss=loss)
            for alg, q, loss in (('dexr', dexr_q, dexr_loss), ('derl', derl_q, derl_loss))
            for beta in (1.0, 1000.0) for s in range(5)]


def test_fig9_compares_dexr_with_derl_by_the_size_of_the_error_and_the_bellman_error():
    from dexr_ros.reporting import q_accuracy as qa
    # DEXR 2..6 off (|error| / S 0.02..0.06), DeRL 50..90 above G: DeRL over-estimates.
    text, rows = qa.q_accuracy(_fig9(lambda s: 102 + s, lambda s: 150 + 10 * s))
    rows = dict(rows)
    assert set(rows) == {'q_size', 'q_derl_over', 'q_dexr_accurate', 'bellman'}
    assert 'S = 100.0, the largest mean abs(G) of any cell' in text
    assert '| dexr | 5 | 0.04 [' in text and '| derl | 5 | 0.70 [' in text
    assert 'dexr 0.04 [' in rows['q_size'] and 'derl 0.70 [' in rows['q_size']
    assert rows['q_size'].endswith('| yes: its interval lies beyond every other |')
    assert rows['q_derl_over'].endswith('| yes: its interval lies above 0 |')
    assert rows['q_dexr_accurate'].endswith('| yes: the error 0.04 [0.03, 0.05] lies inside '
                                            '+-0.10 |')
    # sqrt(loss / 2) / S: dexr 1 / 100, derl 5 / 100.
    assert 'dexr 0.010 [0.010, 0.010], derl 0.050 [' in rows['bellman']
    assert rows['bellman'].endswith('| yes: its interval lies beyond every other |')


def test_fig9_rows_say_no_where_the_data_go_the_other_way():
    from dexr_ros.reporting import q_accuracy as qa
    # DEXR under-estimates by 40..44 (a larger error than DeRL's, which under-estimates by 5).
    rows = dict(qa.q_accuracy(_fig9(lambda s: 60 - s, lambda s: 95 - 0.5 * s,
                                    dexr_loss=50.0, derl_loss=2.0))[1])
    assert rows['q_size'].endswith("| no: derl's error is lower, the intervals apart |")
    assert rows['q_derl_over'].endswith('| no: its interval lies below 0 (it under-estimates) |')
    assert rows['q_dexr_accurate'].startswith('| DEXR estimates its Q accurately')
    assert '| no: the error -0.42 [' in rows['q_dexr_accurate']
    assert rows['bellman'].endswith("| no: derl's Bellman error is lower, the intervals apart |")
    # Spread seeds: neither shown.
    rows = dict(qa.q_accuracy(_fig9(lambda s: 100 + (-1) ** s * 15,
                                    lambda s: 100 + 30 * (s - 2)))[1])
    assert rows['q_derl_over'].endswith('| not shown: its interval includes 0 |')
    assert '| not shown: the error' in rows['q_dexr_accurate']
    # Without a training log, no Bellman row (nothing to read); the maze has no Q rows.
    runs = [_run('Hopper', a, 1.0, s, [1, 2], q=60.0) for a in ('dexr', 'derl') for s in range(3)]
    assert 'bellman' not in dict(qa.q_accuracy(runs)[1])
    maze = [_run('PointMaze-MediumUMaze', a, 1.0, s, [0, 1], q=1.0, g=0.5)
            for a in ('dexr', 'derl') for s in range(3)]
    assert qa.q_accuracy(maze) == ('', [])


def _betas(finals, task='Hopper', betas=(1.0, 1000.0)):
    """finals[alg](beta, seed) -> final score, 5 seeds; td3 too where finals has it."""
    runs = [_run(task, alg, beta, s, [0, f(beta, s)]) for alg, f in finals.items()
            if alg != 'td3' for beta in betas for s in range(5)]
    if 'td3' in finals:
        runs += [_run(task, 'td3', 0.0, s, [0, finals['td3'](0.0, s)]) for s in range(5)]
    return runs


def test_dexr_keeps_its_return_only_where_its_own_drop_lies_within_the_margin():
    from dexr_ros.reporting.robustness import robustness
    # The best cell: td3 at 1000 + 2 on average -> margin +-100. DEXR loses 20 +- 2: kept.
    flat = {'dexr': lambda b, s: 500 - 20 * (b > 1) + s, 'exp': lambda b, s: 500 - 300 * (b > 1)
            + s, 'td3': lambda b, s: 1000 + s}
    text, rows = robustness(_betas(flat))
    assert 'margin +-100 = 10% of 1002, the best mean final return of any cell of the setting ' \
        '(td3, n = 5)' in text
    assert '| dexr | 5 | 502 [' in text and '| 20 [20, 20] |' in text
    keeps = dict(rows)['beta_keeps']
    assert keeps.endswith("| yes: DEXR's drop 20 [20, 20] lies at or below +100 |")
    assert 'margin +-100 = 10% of 1002' in keeps
    less = [r for k, r in rows if k == 'beta_less']
    assert len(less) == 1 and less[0].endswith('| yes: its interval lies beyond every other |')
    # DEXR loses 300, Exp 20: its own drop lies beyond the margin, and it loses more.
    lossy = dict(flat, dexr=flat['exp'], exp=flat['dexr'])
    rows = robustness(_betas(lossy))[1]
    assert dict(rows)['beta_keeps'].endswith("| no: DEXR's drop 300 [300, 300] lies above +100 |")
    assert dict(rows)['beta_less'].endswith("| no: exp's drop is lower, the intervals apart |")
    # Seeds spread past the margin: neither.
    noisy = dict(flat, dexr=lambda b, s: 500 - (b > 1) * 150 * (s - 2))
    assert '| not shown: DEXR\'s drop 0 [' in dict(robustness(_betas(noisy))[1])['beta_keeps']


def test_the_margin_comes_from_the_settings_best_cell_never_from_a_reference_near_zero():
    from dexr_ros.reporting import scales
    # Every cell near 0 but one: the margin is a share of the best, not of a near-zero mean.
    runs = _betas({'dexr': lambda b, s: 0.5 + s * 0.1, 'exp': lambda b, s: 200.0 + s})
    margin = scales.margin_for(runs, runs[0])
    assert round(margin.value, 6) == 20.2 and '10% of 202' in str(margin)
    assert 'exp, beta 1' in str(margin)
    # No positive cell at all: no margin (the rows say "not shown"), never +-0.
    down = _betas({'dexr': lambda b, s: -10.0 - s})
    assert np.isnan(scales.margin_for(down, down[0]).value)
    from dexr_ros.reporting.robustness import robustness
    assert '| not shown: no scores or no margin |' in dict(robustness(down)[1])['beta_keeps']
    # A maze's margin is absolute; a success that starts at 0 has nothing to keep.
    maze = _betas({'dexr': lambda b, s: 0.0}, task='PointMaze-MediumUMaze',
                  betas=(1.0, 10000.0))
    assert scales.margin_for(maze, maze[0]).value == scales.SUCCESS_MARGIN
    row = dict(robustness(maze)[1])['beta_keeps']
    assert '| Fig. 3 |' in row and '| not shown: nothing to keep' in row
    solved = _betas({'dexr': lambda b, s: 1.0 if b == 1 else 0.0}, task='PointMaze-MediumUMaze',
                    betas=(1.0, 10000.0))
    assert dict(robustness(solved)[1])['beta_keeps'].endswith(
        "| no: DEXR's drop 1.00 [1.00, 1.00] lies above +0.20 |")


def test_favourable_or_comparable_to_the_better_of_exp_and_td3():
    from dexr_ros.reporting.robustness import robustness
    base = {'exp': lambda b, s: 400 + s, 'td3': lambda b, s: 1000 + s}

    def row(dexr):
        return dict(robustness(_betas(dict(base, dexr=dexr)))[1])['td3_or_exp']
    # td3 is the better (1002); DEXR 950: 52 below it, inside the margin of 100.
    near = row(lambda b, s: 950 + s)
    assert 'the better by mean: td3' in near and 'dexr - td3 (seeds resampled per cell) -50 [' \
        in near and '(Hopper, 10k steps, (64, 64) nets, beta 1)' in near
    # (unpaired: each cell's seeds resampled on their own, so the interval has a width)
    assert '| yes: dexr - td3 -50 [-52, -48] lies at or above -100 |' in near
    assert row(lambda b, s: 500 + s).endswith('| no: dexr - td3 -500 [-502, -498] lies below '
                                              '-100 |')
    assert '| not shown: dexr - td3' in row(lambda b, s: 900 + 100 * (s - 2))
    # Exp the better: DEXR is measured against Exp at the same beta.
    exp_better = dict(robustness(_betas({'dexr': lambda b, s: 1500 + s, 'exp': lambda b, s:
                                         1400 + s, 'td3': lambda b, s: 1000 + s}))[1])
    assert 'the better by mean: exp (beta 1)' in exp_better['td3_or_exp']
    assert exp_better['td3_or_exp'].endswith('| yes: dexr - exp 100 [98, 102] lies at or above '
                                             '-150 |')


def test_equivalence_rows_take_the_settings_margin_and_state_it():
    """bf16 against an fp32 twin that scores near 0: the margin is 10% of the setting's best
    cell (exp at 500), not 10% of the twin's ~2, and the row says so."""
    from dataclasses import replace
    from dexr_ros.reporting import claims as rc
    fp32 = [_run('Hopper', 'dexr', 1.0, s, [0, 1 + s]) for s in range(3)]
    bf16 = [replace(r, precision='bf16', evals={**r.evals, 'mean_return': r.evals['mean_return']
                                                 + 10}) for r in fp32]
    other = [_run('Hopper', 'exp', 1.0, s, [0, 500]) for s in range(3)]
    _, [(_, row)] = rc.precision_comparison(fp32 + bf16 + other)
    assert 'margin +-50.0 = 10% of 500.0, the best mean final return of any cell of the ' \
        'setting (exp, beta 1, n = 3)' in row
    assert row.endswith('| yes: final, the difference 10.0 [10.0, 10.0] lies inside +-50.0; over '
                        'evaluations, the difference 10.0 [10.0, 10.0] lies inside +-50.0 |')
    # Without the other cell the best is the fp32 twin itself (2): 10 apart is beyond +-0.2.
    _, [(_, row)] = rc.precision_comparison(fp32 + bf16)
    assert '| no: final, the difference 10.0 [10.0, 10.0] lies beyond +-0.2;' in row


def test_the_settings_table_sets_each_grids_budget_and_widths_beside_the_papers(tmp_path):
    import yaml
    from dataclasses import replace
    from dexr_ros.reporting.settings import settings_table
    runs = []
    for alg, hidden in (('dexr', (64, 64)), ('td3', (64, 64)), ('eipo', (64, 64))):
        for s in range(2):
            r = replace(_run('Hopper', alg, 1.0, s, [0, 1, 2]), hidden=hidden,
                        path=tmp_path / alg / str(s))
            r.path.mkdir(parents=True)
            (r.path / 'config.yaml').write_text(yaml.safe_dump(
                {'agent': {'intrinsic': {'hidden': [32, 32]}}}))
            runs.append(r)
    text = settings_table([('g', runs)])
    assert 'does not state its training budgets in the text' in text
    assert '| g | Hopper | dexr, td3 | 2 | 15k | (64, 64) | (256, 256) (A.4.1; narrower) | ' \
        '(32, 32) | not stated |' in text
    assert '| g | Hopper | eipo | 2 | 15k | (64, 64) | (64, 64) (A.4.2; as the paper) |' in text
    # TD3 alone has no intrinsic model to show.
    assert '| (256, 256) (A.4.1; narrower) | - | not stated |' in settings_table(
        [('g', [r for r in runs if r.algorithm == 'td3'])])
