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
    assert (out / 'checkpoint.pt').is_file()            # the learner's final checkpoint
    assert not wait_no_processes(out, 10)


def test_a_killed_bringup_leaves_no_node_training(tmp_path, ros_domain_id):
    proc, out = start(tmp_path)
    assert len(processes_mentioning(str(out))) >= 3     # learner, sim, policy
    proc.kill()                                          # SIGKILL: no handler runs
    proc.wait(timeout=10)
    left = wait_no_processes(out, 20)
    assert not left, left
