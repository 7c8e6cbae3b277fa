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
        child.wait(timeout=10)
