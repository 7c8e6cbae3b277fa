"""Every dexr_msgs type crosses from one process to another with every field intact."""
import subprocess
import sys
from pathlib import Path

import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from msg_samples import build_samples, differences

pytestmark = pytest.mark.ros
HERE = Path(__file__).resolve().parent


def test_differences_sees_a_changed_array_element():
    # The comparison itself must be able to fail, or the round-trip test proves nothing.
    a, b = build_samples()['Transition'], build_samples()['Transition']
    assert differences(a, b) == []
    b.next_observation[100] += 1e-3
    b.stamp.nanosec += 1
    assert differences(a, b) == ['stamp.nanosec', 'next_observation']


def test_every_message_type_round_trips_between_processes(ros_context, executor, spin_until):
    import rclpy

    expected = build_samples()
    child = subprocess.Popen([sys.executable, str(HERE / 'sample_publisher.py')], cwd=HERE,
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        node = rclpy.create_node('sample_checker', context=ros_context)
        executor.add_node(node)
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        received = {}
        for name, msg in expected.items():
            node.create_subscription(type(msg), 'samples/' + name.lower(),
                                     lambda m, n=name: received.setdefault(n, m), qos)
        spin_until(lambda: len(received) == len(expected) or child.poll() is not None,
                   timeout=30.0, what='one sample of every message type')
        assert child.poll() is None, 'publisher died: ' + child.stdout.read()
        for name, msg in expected.items():
            assert differences(msg, received[name]) == [], name
        node.destroy_node()
    finally:
        child.terminate()
        try:
            child.wait(timeout=10)
        except subprocess.TimeoutExpired:   # SIGTERM unseen (a loaded CI host): still clean up,
            child.kill()                    # and let the test's own failure, if any, show
            child.wait()


def test_refusals_are_counted_by_kind_in_flat_memory_under_a_flood():
    """A forged weights stream once made one counter per version (623 keys, a 158 MB status):
    kinds leave the numbers out and are capped, each keeping its count and latest example."""
    import logging
    from dexr_ros.nodes.messages import RejectCounter
    reject = RejectCounter(logging.getLogger('flood'))
    for v in range(10_000):
        reject('weights', f'version {v} is not newer than {10 ** 18}')
        reject('transition', f'actor id {v} is not one of this run\'s actors (0-0)')
    assert reject.total == 20_000
    assert reject.counts == {
        'weights: version N is not newer than N': 10_000,
        "transition: actor id N is not one of this run's actors (N-N)": 10_000}
    assert reject.last['weights: version N is not newer than N'].endswith('version 9999 is not '
                                                                          f'newer than {10 ** 18}')
    for i in range(100):            # many kinds of nonsense: capped, the rest as 'other'
        reject('observation', ' '.join(['word'] * (i % 50)) + chr(65 + i % 26) * (i // 26 + 1))
    # (plus one "other" per kind of message: what the node subscribes to, a fixed set)
    assert len(reject.counts) <= RejectCounter.MAX_KINDS + 1 and reject.total == 20_100
    assert reject.counts['observation: other'] > 0
