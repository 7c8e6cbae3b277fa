"""The in-process runner end to end: a tiny DEXR run writes a complete run directory."""
import csv
import json
import subprocess
import sys

import pytest
import yaml

from dexr_ros.records.checkpoints import load_checkpoint


@pytest.mark.slow
def test_tiny_dexr_run_writes_metrics_and_checkpoint(tmp_path):
    out = tmp_path / 'run'
    cmd = [sys.executable, '-m', 'dexr_ros.train', '--task', 'PointMaze-MediumUMaze',
           '--algorithm', 'dexr', '--intrinsic', 'disagreement', '--beta', '10000',
           '--steps', '1200', '--start-steps', '200', '--eval-every', '600',
           '--eval-episodes', '1', '--hidden', '16', '16', '--seed', '3', '--threads', '1',
           '--truncation-p', '0.05', '--out', str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert 'done: 1200 steps' in proc.stdout
    assert '1200/1200' in proc.stderr                       # the progress bar reached the end

    config = yaml.safe_load((out / 'config.yaml').read_text())
    assert config['agent']['beta'] == 10000.0 and config['truncation']['truncation_p'] == 0.05

    episodes = list(csv.DictReader(open(out / 'episodes.csv')))
    assert len(episodes) >= 1
    assert {'return', 'success', 'ext_steps', 'switched', 'truncation_p'} <= set(episodes[0])
    evals = list(csv.DictReader(open(out / 'evaluations.csv')))
    assert [int(r['env_steps']) for r in evals] == [600, 1200]
    assert {'mean_return', 'success_rate', 'q_estimate', 'discounted_return'} <= set(evals[0])
    train = list(csv.DictReader(open(out / 'train.csv')))
    assert {'ext/critic_loss', 'int/critic_loss', 'intrinsic_reward', 'intrinsic_loss'} \
        <= set(train[0])
    assert list((out / 'tb').glob('events.out.tfevents.*'))

    ckpt = load_checkpoint(out / 'checkpoint.pt')
    assert ckpt['env_steps'] == 1200
    assert ckpt['learner']['names'] == ['ext', 'int']       # the fast learner's stacks
    assert ckpt['learner']['updates'] == 1000


def test_bad_arguments_are_refused_with_a_reason(tmp_path):
    proc = subprocess.run([sys.executable, '-m', 'dexr_ros.train', '--task', 'NoSuchTask',
                           '--steps', '10', '--out', str(tmp_path / 'r')],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and 'unknown task' in proc.stderr
    proc = subprocess.run([sys.executable, '-m', 'dexr_ros.train', '--truncation-p', '1.5',
                           '--out', str(tmp_path / 'r')],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and 'truncation_p must be in [0, 1]' in proc.stderr


@pytest.mark.slow
@pytest.mark.parametrize('task', ['gym:Pendulum-v1', 'user_envs:make_drift'])
def test_a_gymnasium_env_or_a_users_factory_trains(tmp_path, task):
    import os
    from pathlib import Path
    out = tmp_path / 'run'
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).parent))   # user_envs importable
    proc = subprocess.run([sys.executable, '-m', 'dexr_ros.train', '--task', task,
                           '--algorithm', 'dexr', '--steps', '450', '--start-steps', '100',
                           '--eval-every', '450', '--eval-episodes', '1', '--hidden', '8', '8',
                           '--threads', '1', '--no-progress', '--out', str(out)],
                          capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    config = yaml.safe_load((out / 'config.yaml').read_text())
    assert config['task'] == task
    # A.1's rule for a task without an A.5 entry: 1 - gamma, toward 1/H
    horizon = 200 if task.startswith('gym:') else 1000
    assert config['truncation']['truncation_p_final'] == pytest.approx(min(0.01, 1 / horizon))
    ckpt = load_checkpoint(out / 'checkpoint.pt')
    assert ckpt['learner']['updates'] == 350
    assert 'resume' not in ckpt          # not a MuJoCo env: no mid-episode snapshot
    resumed = subprocess.run([sys.executable, '-m', 'dexr_ros.train', '--resume', str(out)],
                             capture_output=True, text=True, timeout=120, env=env)
    assert resumed.returncode == 2 and 'no resume state' in resumed.stderr


def test_a_discrete_env_is_refused_with_one_line(tmp_path):
    proc = subprocess.run([sys.executable, '-m', 'dexr_ros.train', '--task', 'gym:CartPole-v1',
                           '--steps', '10', '--out', str(tmp_path / 'r')],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1] == (
        "error: task 'gym:CartPole-v1': its action space is Discrete(2); dexr_ros trains on "
        'flat Box observation and action spaces')


@pytest.mark.slow
def test_ctrl_c_keeps_a_checkpoint_and_resume_finishes_the_same_run(tmp_path):
    import signal
    import time

    import numpy as np

    from dexr_ros.records.runio import load_arrays
    base = [sys.executable, '-m', 'dexr_ros.train', '--task', 'PointMaze-MediumUMaze',
            '--algorithm', 'dexr', '--steps', '1600', '--start-steps', '100',
            '--eval-every', '800', '--eval-episodes', '1', '--hidden', '8', '8',
            '--threads', '1', '--no-progress']
    whole, cut = tmp_path / 'whole', tmp_path / 'cut'
    assert subprocess.run(base + ['--out', str(whole)], capture_output=True,
                          timeout=600).returncode == 0
    proc = subprocess.Popen(base + ['--out', str(cut)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    while not (cut / 'checkpoint.pt').is_file():          # past the evaluation at 800
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and f'--resume {cut}' in err
    stopped = load_checkpoint(cut / 'checkpoint.pt')['env_steps']
    assert 800 <= stopped < 1600
    resumed = subprocess.run([sys.executable, '-m', 'dexr_ros.train', '--resume', str(cut),
                              '--no-progress'], capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert f'from step {stopped}' in resumed.stdout
    a, b = load_arrays(whole / 'replay.npz'), load_arrays(cut / 'replay.npz')
    assert all(np.array_equal(a[k], b[k]) for k in a)      # Ctrl-C at a step boundary: exact
    wa, wb = load_checkpoint(whole / 'checkpoint.pt'), load_checkpoint(cut / 'checkpoint.pt')
    for name, t in wa['learner']['critic'].items():
        assert (t - wb['learner']['critic'][name]).abs().max().item() < 1e-6, name


def test_resume_with_steps_takes_a_finished_run_on_to_a_larger_budget(tmp_path, capsys):
    from dexr_ros.runners.train import main
    out = tmp_path / 'run'
    assert main(['--task', 'Hopper', '--algorithm', 'td3', '--steps', '200', '--start-steps',
                 '50', '--eval-every', '100', '--eval-episodes', '1', '--hidden', '8', '8',
                 '--threads', '1', '--no-progress', '--out', str(out)]) == 0
    capsys.readouterr()
    assert main(['--resume', str(out), '--steps', '150']) == 2
    assert 'at step 200; it cannot continue to 150' in capsys.readouterr().err
    assert main(['--resume', str(out), '--steps', '300', '--no-progress']) == 0
    got = capsys.readouterr()
    assert '1 member(s) from step 200 to 300' in got.out
    # Hopper's p reaches its floor at the first budget's end: said, not hidden.
    assert 'p keeps the schedule of the first budget (it reaches its floor at step 200' in got.err
    assert load_checkpoint(out / 'checkpoint.pt')['env_steps'] == 300
    evals = list(csv.DictReader(open(out / 'evaluations.csv')))
    assert [int(r['env_steps']) for r in evals] == [100, 200, 300]
    assert yaml.safe_load((out / 'config.yaml').read_text())['steps'] == 300
    # The run recorded its host itself, once per start (issue 41: no CPU added later by hand).
    from dexr_ros.records.host import cpu_description
    from dexr_ros.records.runio import recorded_cpu
    starts = json.loads((out / 'host.json').read_text())['starts']
    assert [s['cpu'] for s in starts] == [cpu_description()] * 2
    assert recorded_cpu(out) == cpu_description()


def test_a_grid_jobs_progress_line_says_how_long_is_left():
    import time
    from types import SimpleNamespace
    from dexr_ros.runners.train import PopulationTrainer
    job = SimpleNamespace(cfg=SimpleNamespace(task='Hopper', steps=100_000, start_steps=10_000,
                                              agent=SimpleNamespace(algorithm='dexr')),
                          k=2, info=SimpleNamespace(has_success=False),
                          last_eval=[{'mean_return': 100.0}, {'mean_return': 200.0}])
    # 5000 steps in the last 500 s: 10 steps/s, 75k steps to go at step 25k.
    job._progress_mark = (time.monotonic() - 500.0, 20_000)
    line = PopulationTrainer._progress_line(job, 25_000)
    assert line.startswith('Hopper dexr x2: step 25000/100000 (10.0 steps/s, ~2h0')
    assert 'm left), eval return 150.00 (mean of 2)' in line
    job._progress_mark = (time.monotonic() - 500.0, 95_000)
    assert '(10.0 steps/s), eval' in PopulationTrainer._progress_line(job, 100_000)   # done
    # Uniformly random start steps say nothing of the learning steps' pace (HalfCheetah's
    # 10k read '~0h00m left' with 20k learning steps, an hour, to go).
    job._progress_mark = (time.monotonic() - 10.0, 5_000)
    line = PopulationTrainer._progress_line(job, 10_000)
    assert '(500.0 steps/s, random start steps, no estimate yet)' in line and 'left' not in line


def test_a_run_trains_again_from_its_own_record(tmp_path, capsys):
    """`train --config <run>/config.yaml` reads what the run wrote about itself (precision,
    device, population beside the RunConfig fields) and gives the same run."""
    from dexr_ros.train import main
    first, again = tmp_path / 'first', tmp_path / 'again'
    assert main(['--task', 'Hopper', '--algorithm', 'dexr', '--steps', '160', '--start-steps',
                 '40', '--eval-every', '80', '--eval-episodes', '1', '--hidden', '8', '8',
                 '--intrinsic-hidden', '8', '8', '--threads', '1', '--no-progress', '--out',
                 str(first)]) == 0
    assert main(['--config', str(first / 'config.yaml'), '--no-progress',
                 '--out', str(again)]) == 0
    assert (first / 'evaluations.csv').read_text() == (again / 'evaluations.csv').read_text()
    assert (first / 'episodes.csv').read_text() == (again / 'episodes.csv').read_text()


def test_a_kept_cell_of_the_results_page_reads_as_the_config_it_ran():
    """The page's kept data (docs/results/data) names runs anyone can train again, those
    recorded before p followed the step count too."""
    from pathlib import Path
    from dexr_ros.core.config import to_dict
    from dexr_ros.runners.train import build_parser, config_from_args
    kept = Path(__file__).resolve().parents[1] / 'docs' / 'results' / 'data'
    for cell in ('evidence-beta/Hopper/td3/s0', 'evidence-beta/Hopper/dexr-disagreement-b1/s0'):
        path = kept / cell / 'config.yaml'
        args = build_parser().parse_args(['--config', str(path)])
        cfg = config_from_args(args)
        recorded = yaml.safe_load(path.read_text())
        assert args.precision == recorded['precision'] == 'fp32'
        plain = to_dict(cfg)

        def same(ours, theirs, where):   # every recorded value (newer fields have defaults)
            for key, value in theirs.items():
                if isinstance(value, dict):
                    same(ours[key], value, f'{where}.{key}')
                else:
                    assert ours[key] == value, f'{where}.{key}'
        same(plain, {k: recorded[k] for k in ('task', 'steps', 'seed', 'start_steps',
                                              'agent')}, cell)
        t = plain['truncation']
        assert t['truncation_p'] == recorded['truncation']['truncation_p']
        if recorded['agent']['algorithm'] == 'dexr':     # the per-episode decay's intent
            assert (t['truncation_decay_start'], t['truncation_decay_steps']) == (1000, 29000)


def test_a_population_from_the_command_line_writes_one_run_directory_per_member(tmp_path):
    """--seeds x --betas: one member per pair, each its own complete run with its own seed
    and beta recorded (the README's population command)."""
    from dexr_ros.train import main
    root = tmp_path / 'pop'
    assert main(['--task', 'Hopper', '--algorithm', 'dexr', '--steps', '150',
                 '--start-steps', '100', '--eval-every', '150', '--eval-episodes', '1',
                 '--hidden', '8', '8', '--intrinsic-hidden', '8', '8', '--threads', '1',
                 '--seeds', '0', '1', '--betas', '1', '100', '--no-progress',
                 '--out', str(root)]) == 0
    dirs = sorted(p.name for p in root.iterdir())
    assert dirs == ['Hopper-dexr-b1-s0', 'Hopper-dexr-b1-s1', 'Hopper-dexr-b100-s0',
                    'Hopper-dexr-b100-s1']
    for name in dirs:
        cfg = yaml.safe_load((root / name / 'config.yaml').read_text())
        beta, seed = name.split('-b')[1].split('-s')
        assert (cfg['agent']['beta'], cfg['seed']) == (float(beta), int(seed))
        ckpt = load_checkpoint(root / name / 'checkpoint.pt')
        assert ckpt['env_steps'] == 150 and ckpt['learner']['updates'] == 50
        assert [int(r['env_steps']) for r in csv.DictReader(
            open(root / name / 'evaluations.csv'))] == [150]
    # the members are different runs (their own seeds), not one run written four times
    # (across betas the evaluated ext may agree this early: beta moves only int)
    for beta in ('1', '100'):
        assert (root / f'Hopper-dexr-b{beta}-s0' / 'evaluations.csv').read_text() != \
            (root / f'Hopper-dexr-b{beta}-s1' / 'evaluations.csv').read_text()


@pytest.fixture
def small_disk(tmpfs):
    """A 600 kB tmpfs as the run's disk."""
    return tmpfs('600k')


def test_a_full_disk_stops_the_run_in_one_line_and_resume_finishes_it(small_disk, capsys):
    """Issue 42: the write that does not fit stops the run cleanly (exit 1, one line naming
    the file), leaves no temp file and no torn CSV row, the last checkpoint loads, and after
    space is freed --resume finishes the budget."""
    from dexr_ros.runners.train import main
    out = small_disk / 'run'
    assert main(['--task', 'Hopper', '--algorithm', 'td3', '--steps', '3000', '--start-steps',
                 '200', '--eval-every', '500', '--eval-episodes', '1', '--hidden', '8', '8',
                 '--threads', '1', '--no-progress', '--out', str(out)]) == 1
    err = capsys.readouterr().err
    [line] = [x for x in err.splitlines() if x.startswith('error:')]
    assert 'No space left on device' in line and f'--resume {out}' in line
    assert 'Traceback' not in err
    assert not list(out.glob('*.tmp*'))
    for path in out.glob('*.csv'):
        rows = list(csv.reader(open(path, newline='')))
        assert {len(r) for r in rows} == {len(rows[0])}, f'{path.name} has a torn row'
    saved = load_checkpoint(out / 'checkpoint.pt')['env_steps']
    assert 0 < saved < 3000
    subprocess.run(['mount', '-o', 'remount,size=8m', str(small_disk)], check=True)
    assert main(['--resume', str(out), '--no-progress']) == 0
    assert load_checkpoint(out / 'checkpoint.pt')['env_steps'] == 3000
    evals = [int(r['env_steps']) for r in csv.DictReader(open(out / 'evaluations.csv'))]
    assert evals == list(range(500, 3001, 500))
