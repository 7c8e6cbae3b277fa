"""SIGTERM, SIGHUP and SIGKILL of the bringup: a clean stop, or at least no orphan node."""
import signal
import subprocess
import sys
import time

import pytest
import yaml

from test_bringup import processes_mentioning

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def start(tmp_path):
    config, out = tmp_path / 'config.yaml', tmp_path / 'run'
    config.write_text(yaml.safe_dump({
        'learner': {'ros__parameters': {'task': 'PointMaze-MediumUMaze', 'hidden': [8, 8],
                                        'batch_size': 16, 'steps': 10 ** 6, 'start_steps': 50,
                                        'eval_every': 0, 'log_every': 50, 'threads': 1}},
        'sim': {'ros__parameters': {'horizon': 50}}}))
    proc = subprocess.Popen([sys.executable, '-m', 'dexr_ros.bringup', '--config', str(config),
                             '--out', str(out), '--no-progress'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 120
    while not (out / 'train.csv').is_file():            # the learner is training
        assert proc.poll() is None, proc.stdout.read()[-3000:]
        assert time.monotonic() < deadline, 'training never started'
        time.sleep(0.5)
    return proc, out


def wait_no_processes(out, seconds):
    deadline = time.monotonic() + seconds
    while processes_mentioning(str(out)) and time.monotonic() < deadline:
        time.sleep(0.25)
    return processes_mentioning(str(out))


@pytest.mark.parametrize('signum,code', [(signal.SIGTERM, 0), (signal.SIGHUP, 129)])
def test_sigterm_and_sighup_stop_the_run_like_ctrl_c(tmp_path, ros_domain_id, signum, code):
    proc, out = start(tmp_path)
    proc.send_signal(signum)
    try:
        proc.wait(timeout=90)
    finally:
        if proc.poll() is None:
            proc.kill()
    output = proc.stdout.read()
    assert proc.returncode == code, output[-3000:]
    assert 'Traceback' not in output
    assert f'stopped by {signal.Signals(signum).name}' in output
    # The learner's final checkpoint loads into a learner and holds the transitions it took.
    from dexr_ros.records.checkpoints import load_trained
    from dexr_ros.records.runio import load_arrays
    _, ckpt, learner = load_trained(out)
    assert ckpt['env_steps'] > 50 and ckpt['learner']['updates'] > 0     # past start_steps
    assert set(learner.actors()) == {'ext', 'int'}                       # dexr's two agents
    assert len(load_arrays(out / 'replay.npz')['reward']) == ckpt['env_steps']
    assert not wait_no_processes(out, 10)


def test_a_killed_bringup_leaves_no_node_training(tmp_path, ros_domain_id):
    proc, out = start(tmp_path)
    assert len(processes_mentioning(str(out))) >= 3     # learner, sim, policy
    proc.kill()                                          # SIGKILL: no handler runs
    proc.wait(timeout=10)
    left = wait_no_processes(out, 20)
    assert not left, left


def test_an_interrupted_run_resumes_where_its_checkpoint_left_it(tmp_path, ros_domain_id):
    import csv

    from dexr_ros.records.checkpoints import load_checkpoint
    from dexr_ros.records.runio import load_arrays
    config, out = tmp_path / 'config.yaml', tmp_path / 'run'
    config.write_text(yaml.safe_dump({
        'learner': {'ros__parameters': {'task': 'PointMaze-MediumUMaze', 'hidden': [8, 8],
                                        'batch_size': 16, 'steps': 1200, 'start_steps': 50,
                                        'eval_every': 0, 'log_every': 50, 'threads': 1}},
        'policy': {'ros__parameters': {'truncation_p': 0.5, 'truncation_p_final': 0.01,
                                       'truncation_decay_start': 50,
                                       'truncation_decay_steps': 1150}},
        'sim': {'ros__parameters': {'horizon': 50}}}))
    proc = subprocess.Popen([sys.executable, '-m', 'dexr_ros.bringup', '--config', str(config),
                             '--out', str(out), '--no-progress'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 120
    while not (out / 'episodes.csv').is_file() or len(
            (out / 'episodes.csv').read_text().splitlines()) < 4:
        assert proc.poll() is None and time.monotonic() < deadline, proc.stdout.read()[-2000:]
        time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=90) == 0
    first = load_checkpoint(out / 'checkpoint.pt')
    stopped_at = first['env_steps']
    assert 0 < stopped_at < 1200
    episodes_before = first['counters']['episodes']
    assert len(load_arrays(out / 'replay.npz')['reward']) == stopped_at
    import json
    from dexr_ros.core.truncation import TruncationSchedule
    schedule = TruncationSchedule()
    schedule.load_state_dict(json.loads((out / 'policy_state.json').read_text())['schedule'])
    assert schedule.p < 0.5 and schedule.step > 50                 # it had decayed

    resumed = subprocess.run([sys.executable, '-m', 'dexr_ros.bringup', '--resume', str(out),
                              '--no-progress'], capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stdout[-3000:] + resumed.stderr[-2000:]
    final = load_checkpoint(out / 'checkpoint.pt')
    assert final['env_steps'] == 1200 and final['learner']['updates'] == 1200 - 50
    assert final['counters']['version'] > first['counters']['version']
    assert len(load_arrays(out / 'replay.npz')['reward']) == 1200          # the buffer grew on
    rows = list(csv.DictReader(open(out / 'episodes.csv')))
    totals = [int(r['episodes_total']) for r in rows]
    assert totals == list(range(1, len(totals) + 1))       # one count, across the resume
    assert totals[-1] > episodes_before
    log = (out / 'logs' / 'learner.log').read_text()
    assert f'resumed run {first["run_id"]} at {stopped_at} transitions' in log
    # The policy's schedule went on from where it stood (not from the initial p), and ended
    # near the floor at the budget's end, as one uninterrupted run would.
    assert 'continuing from' in (out / 'logs' / 'policy.log').read_text()
    p_rows = [(int(r['env_steps']), float(r['truncation_p'])) for r in rows]
    assert all(p < 0.5 for s, p in p_rows if s > stopped_at)
    assert p_rows[-1][1] == pytest.approx(schedule.p_at(p_rows[-1][0]), rel=0.05)
    assert not wait_no_processes(out, 10)
