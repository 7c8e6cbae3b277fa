"""Fault injection: kill -9 the learner, then the sim, then the policy of a running bringup;
the run restarts each, reaches its budget, and nothing is left running."""
import os
import signal
import subprocess
import sys

import pytest
import yaml
from dexr_msgs.msg import LearnerStatus

from dexr_ros.records.runio import load_checkpoint
from test_bringup import LATCHED, processes_mentioning

pytestmark = [pytest.mark.ros, pytest.mark.slow]
STEPS, START, EVERY, MAX_LAG = 1500, 100, 100, 2


def pid_of(module, out):
    found = [line for line in processes_mentioning(str(out)) if module in line]
    return int(found[0].split()[0]) if found else None


def test_killed_nodes_are_restarted_and_the_run_completes(tmp_path, ros_context, executor,
                                                          spin_until):
    import rclpy
    config, out = tmp_path / 'config.yaml', tmp_path / 'run'
    config.write_text(yaml.safe_dump({
        'learner': {'ros__parameters': {'task': 'PointMaze-MediumUMaze', 'hidden': [16, 16],
                                        'batch_size': 16, 'steps': STEPS, 'start_steps': START,
                                        'eval_every': 0, 'checkpoint_every': EVERY,
                                        'weights_every': 20, 'log_every': 50, 'threads': 1}},
        'sim': {'ros__parameters': {'horizon': 60, 'max_lag': MAX_LAG}}}))
    probe = rclpy.create_node('probe', context=ros_context)
    executor.add_node(probe)
    statuses = []
    probe.create_subscription(LearnerStatus, '/learner_status', statuses.append, LATCHED)
    proc = subprocess.Popen([sys.executable, '-m', 'dexr_ros.bringup', '--config', str(config),
                             '--out', str(out), '--no-progress'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        def trained_past(n):
            return lambda: statuses and statuses[-1].updates > n
        for module, at in (('dexr_ros.nodes.learner', 300), ('dexr_ros.nodes.sim', 700),
                           ('dexr_ros.nodes.policy', 1000)):
            spin_until(trained_past(at), 180.0, f'{at} updates')
            pid = pid_of(module, out)
            assert pid, module
            os.kill(pid, signal.SIGKILL)
            spin_until(lambda: pid_of(module, out) not in (None, pid), 60.0,
                       f'{module} restarted')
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
