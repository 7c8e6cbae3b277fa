"""Fault injection: kill -9 the learner, then the sim, then the policy of a running bringup;
the run restarts each, reaches its budget, and nothing is left running."""
import os
import signal
import subprocess
import sys

import pytest
import yaml
from dexr_msgs.msg import LearnerStatus

from dexr_ros.records.checkpoints import load_checkpoint
from test_bringup import LATCHED, processes_mentioning

pytestmark = [pytest.mark.ros, pytest.mark.slow]
STEPS, START, EVERY, MAX_LAG = 1500, 100, 100, 2


def pid_of(module, out):
    found = [line for line in processes_mentioning(str(out)) if module in line]
    return int(found[0].split()[0]) if found else None


def watched_bringup(ros_context, executor, config, out):
    """A bringup of `config` into `out` (its own process), and the list its learner's
    statuses arrive in, through a probe node on the test's executor."""
    import rclpy
    probe = rclpy.create_node('probe', context=ros_context)
    executor.add_node(probe)
    statuses = []
    probe.create_subscription(LearnerStatus, '/learner_status', statuses.append, LATCHED)
    proc = subprocess.Popen([sys.executable, '-m', 'dexr_ros.bringup', '--config', str(config),
                             '--out', str(out), '--no-progress'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    return proc, statuses


def kill_and_wait(module, out, spin_until):
    """kill -9 the run's node process of `module`, then wait until the bringup restarts it."""
    pid = pid_of(module, out)
    assert pid, module
    os.kill(pid, signal.SIGKILL)
    spin_until(lambda: pid_of(module, out) not in (None, pid), 60.0, f'{module} restarted')


def test_killed_nodes_are_restarted_and_the_run_completes(tmp_path, ros_context, executor,
                                                          spin_until):
    config, out = tmp_path / 'config.yaml', tmp_path / 'run'
    config.write_text(yaml.safe_dump({
        'learner': {'ros__parameters': {'task': 'PointMaze-MediumUMaze', 'hidden': [16, 16],
                                        'batch_size': 16, 'steps': STEPS, 'start_steps': START,
                                        'eval_every': 0, 'checkpoint_every': EVERY,
                                        'weights_every': 20, 'log_every': 50, 'threads': 1}},
        'sim': {'ros__parameters': {'horizon': 60, 'max_lag': MAX_LAG}}}))
    proc, statuses = watched_bringup(ros_context, executor, config, out)
    try:
        def trained_past(n):
            return lambda: statuses and statuses[-1].updates > n
        for module, at in (('dexr_ros.nodes.learner', 300), ('dexr_ros.nodes.sim', 700),
                           ('dexr_ros.nodes.policy', 1000)):
            spin_until(trained_past(at), 180.0, f'{at} updates')
            kill_and_wait(module, out, spin_until)
        spin_until(lambda: proc.poll() is not None, 300.0, 'the run to finish')
    finally:
        if proc.poll() is None:
            proc.kill()
    output = proc.stdout.read()
    assert proc.returncode == 0, output[-4000:]
    for name in ('learner', 'sim', 'policy'):
        assert f'{name} died with code -9; restart 1 of 3' in output, name
    ckpt = load_checkpoint(out / 'checkpoint.pt')
    last = statuses[-1]
    assert last.done and ckpt['env_steps'] == STEPS
    # One update per transition the learner kept: the restored learner went on from its
    # checkpoint; what the dead one had taken since then is lost, at most one interval.
    assert ckpt['learner']['updates'] == STEPS - START
    assert 0 < last.transitions_lost <= EVERY + MAX_LAG + 2
    assert not processes_mentioning(str(out))


def _fill(disk):
    """Write a filler file until the disk refuses more."""
    filler = disk / 'filler'
    with open(filler, 'wb', buffering=0) as f:
        try:
            while True:
                f.write(b'\0' * 65536)
        except OSError:
            pass
    return filler


def _rows_whole(path):
    import csv
    rows = list(csv.reader(open(path, newline='')))
    return {len(r) for r in rows} == {len(rows[0])}


def test_a_full_disk_stops_a_graph_run_in_one_line_and_resume_finishes_it(tmpfs, tmp_path,
                                                                        ros_domain_id):
    """Issue 42: the run directory's disk fills mid-run. The node whose write is refused exits
    WRITE_FAILED, is not restarted (it would fail again), and the bringup stops the run in one
    line naming the file; no CSV has a torn row, no temp file is left, the last checkpoint
    loads, the bag reads back; after space is freed, bringup --resume finishes the budget."""
    import time
    disk = tmpfs('32m')
    config, out = tmp_path / 'config.yaml', disk / 'run'
    config.write_text(yaml.safe_dump({
        'learner': {'ros__parameters': {'task': 'PointMaze-MediumUMaze', 'hidden': [16, 16],
                                        'batch_size': 16, 'steps': 900, 'start_steps': START,
                                        'eval_every': 0, 'checkpoint_every': EVERY,
                                        'weights_every': 20, 'log_every': 50, 'threads': 1}},
        'sim': {'ros__parameters': {'horizon': 60}}}))
    proc = subprocess.Popen([sys.executable, '-m', 'dexr_ros.bringup', '--config', str(config),
                             '--out', str(out), '--no-progress', '--record'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 180
        while not (out / 'checkpoint.pt').is_file() or \
                load_checkpoint(out / 'checkpoint.pt')['env_steps'] < 2 * EVERY:
            assert proc.poll() is None and time.monotonic() < deadline, proc.stdout.read()
            time.sleep(0.2)
        filler = _fill(disk)
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    output = proc.stdout.read()
    assert proc.returncode == 1, output[-3000:]
    lines = [x for x in output.splitlines() if 'could not write its run files' in x]
    assert len(lines) == 1, output[-4000:]
    line = lines[0]
    assert 'No space left on device' in line and f'bringup --resume {out}' in line, line
    assert 'restart 1 of' not in output and 'Traceback' not in output, output[-3000:]
    assert not list(out.rglob('*.tmp'))
    for path in out.glob('*.csv'):
        assert _rows_whole(path), f'{path.name} has a torn row'
    saved = load_checkpoint(out / 'checkpoint.pt')['env_steps']
    assert 2 * EVERY <= saved < 900
    from dexr_ros.records.bags import read_messages
    list(read_messages(out / 'bag'))                  # readable, if cut short
    filler.unlink()
    resumed = subprocess.run([sys.executable, '-m', 'dexr_ros.bringup', '--resume', str(out),
                              '--no-progress'], capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stdout[-3000:] + resumed.stderr[-3000:]
    assert load_checkpoint(out / 'checkpoint.pt')['env_steps'] == 900
    for path in out.glob('*.csv'):
        assert _rows_whole(path), f'{path.name} has a torn row after the resume'
