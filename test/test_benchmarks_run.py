"""The benchmarks run and print their numbers (tiny settings: no timing is asserted). The
population benchmark had stopped running when acting took the run's step count, unnoticed."""
import pytest

from dexr_ros.benchmarks import learner, population


def test_the_population_benchmark_prints_a_row_per_population_and_precision(capsys):
    population.main(['--members', '1', '2', '--precisions', 'fp32', 'bf16', '--steps', '12',
                     '--hidden', '8', '8', '--intrinsic-hidden', '8', '8', '--threads', '1'])
    out = capsys.readouterr().out
    assert 'host: ' in out and 'bf16 matmuls: ' in out
    rows = [line.split() for line in out.splitlines() if line.split()[:1] in (['1'], ['2'])]
    assert [(r[0], r[1]) for r in rows] == [('1', 'fp32'), ('2', 'fp32'), ('1', 'bf16'),
                                            ('2', 'bf16')]
    assert all(float(r[2]) > 0 for r in rows)


@pytest.mark.slow
def test_the_population_benchmark_runs_impl_compiled(capsys):
    """The shapes of test_population's compiled ICM population (Hopper, K=2, (16, 16) nets,
    batch 32), so inductor's graph cache compiles them once for both tests."""
    from dexr_ros.core.population import has_cxx_compiler
    if not has_cxx_compiler():
        pytest.skip("impl 'compiled' needs a C++ compiler")
    population.main(['--members', '2', '--precisions', 'fp32', '--impl', 'compiled',
                     '--algorithm', 'dexr', '--intrinsic', 'icm', '--steps', '12',
                     '--hidden', '16', '16', '--intrinsic-hidden', '16', '16',
                     '--batch-size', '32', '--threads', '1'])
    out = capsys.readouterr().out
    assert 'batch 32' in out
    rows = [line.split() for line in out.splitlines() if line.split()[:1] == ['2']]
    assert len(rows) == 1 and rows[0][1] == 'fp32' and rows[0][-1] == '(compiled)'
    assert float(rows[0][2]) > 0


def test_the_population_benchmark_refuses_too_few_steps_to_time():
    with pytest.raises(SystemExit) as stop:
        population.main(['--members', '1', '--steps', '5'])
    assert stop.value.code == 2


def test_the_learner_benchmark_prints_a_rate_per_learner(capsys):
    learner.main(['--seconds', '0.05', '--threads', '1', '--impl', 'fast',
                  '--precisions', 'fp32', 'bf16'])
    out = capsys.readouterr().out
    assert 'fast bf16 dexr+disagreement' in out and 'collection, no learning' in out


def test_the_learner_benchmark_runs_bf16_in_the_matmul_mode_asked_for(capsys):
    # via fp32 only: torch's own bf16 kernel takes ~0.5 s an update on a CPU without bf16 units
    learner.main(['--seconds', '0.05', '--threads', '1', '--impl', 'fast',
                  '--precisions', 'bf16', '--bf16-matmuls', 'fp32'])
    out = capsys.readouterr().out
    assert 'bf16 matmuls: fp32 (this host: ' in out and 'fast bf16 dexr+disagreement' in out
    with pytest.raises(SystemExit):
        learner.main(['--precisions', 'bf16', '--bf16-matmuls', 'fp16'])


def test_the_learner_profile_prints_each_rounds_other_time(capsys):
    # Tiny learners and few updates: --profile's own took ~25 s here, most of it torch's
    # reading of the profiler's events.
    import numpy as np
    from dexr_ros.core.algorithms import make_learner
    from dexr_ros.core.config import AgentConfig, IntrinsicConfig, TD3Config
    from dexr_ros.core.tasks import make_task
    buf = learner.filled_buffer(make_task('Hopper'), 500)
    tiny = {alg: AgentConfig(algorithm=alg, td3=TD3Config(hidden=(8, 8)),
                             intrinsic=IntrinsicConfig(hidden=(8, 8))) for alg in ('td3', 'dexr')}
    learner.print_profiles({f'fast {alg} fp32': make_learner(11, 3, np.ones(3, np.float32), c)
                            for alg, c in tiny.items()}, buf, rounds=2, updates=4)
    out = capsys.readouterr().out
    assert 'medians of 2 interleaved rounds' in out
    for name in ('fast td3 fp32', 'fast dexr fp32'):
        row = next(line for line in out.splitlines() if line.startswith(name + ' '))
        assert len(row.split('other: ')[1].split(', ')) == 2, row
    assert 'the most time outside matmuls' in out
