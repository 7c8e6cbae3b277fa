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
