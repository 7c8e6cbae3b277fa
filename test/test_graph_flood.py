"""A flood of forged and malformed messages (10,000 per topic, in bursts, from another process
holding actor 0's key) against a running graph: nothing is accepted, training goes on, and the
refusal counters and diagnostics stay small."""
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.serialization import serialize_message

from dexr_ros.security.auth import create_run_keys, write_actor_keys
from dexr_ros.nodes.messages import RejectCounter
from graph_helpers import graph_with_forger

pytestmark = pytest.mark.ros

PER_TOPIC, BURST = 10_000, 500


@pytest.fixture
def graph(ros_context, executor, tmp_path):
    keys = write_actor_keys(create_run_keys(tmp_path / 'keys'), [0])
    for item in graph_with_forger(ros_context, executor, tmp_path / 'run', key_dir=keys,
                                  learner_extra={'weights_every': 10}):
        yield item, keys


def test_a_flood_is_refused_and_training_goes_on(graph, spin_until):
    ((learner, policy, sim), _, _), keys = graph
    spin_until(lambda: learner.learner.updates > 20 and policy.version >= 1, 60.0, 'training')

    def rate_over(until):
        u, s, t = learner.learner.updates, sim.actor_steps, time.monotonic()
        until()
        dt = time.monotonic() - t
        return (learner.learner.updates - u) / dt, (sim.actor_steps - s) / dt

    clock = time.monotonic()
    before = rate_over(lambda: spin_until(lambda: time.monotonic() > clock + 3.0, 10.0, '3 s'))
    proc = subprocess.Popen([sys.executable, str(Path(__file__).parent / 'flood_publisher.py'),
                             str(keys), learner.run_id, str(PER_TOPIC), str(BURST)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    try:
        spin_until(lambda: 'matched\n' in lines or proc.poll() is not None, 60.0,
                   'the flooder matched')
        during = rate_over(lambda: spin_until(lambda: proc.poll() is not None, 300.0,
                                              'the flood to end'))
    finally:
        if proc.poll() is None:
            proc.kill()
        reader.join(10)
    assert proc.returncode == 0 and lines[-1].startswith('flooded'), ''.join(lines)
    print(f'\nupdates/s, env steps/s: before {before[0]:.1f}, {before[1]:.1f}; during the flood '
          f'({PER_TOPIC} per topic in {lines[-1].split()[1]} s) {during[0]:.1f}, '
          f'{during[1]:.1f}')
    # Nothing was accepted: no forged weights, status, transitions or actor 1.
    assert policy.version < 2 ** 40 and not learner.done and 1 not in learner.processed
    assert learner.processed[0] < 10 ** 6 and sim.actor_steps < 10 ** 6
    for node in (learner, policy, sim):
        assert node.reject.total > 100                       # the flood reached it
        assert len(node.reject.counts) <= RejectCounter.MAX_KINDS + 6
        size = len(serialize_message(DiagnosticArray(status=[node.diagnostics.status()])))
        assert size < 16_000, size
    assert during[0] > 0 and during[1] > 0                   # training went on meanwhile
    updates = learner.learner.updates
    spin_until(lambda: learner.learner.updates > updates + 30, 60.0, 'training after it')
