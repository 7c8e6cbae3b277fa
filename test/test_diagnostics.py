"""Every node reports its state on /diagnostics (diagnostic_msgs/DiagnosticArray)."""
import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from dexr_msgs.msg import Transition

from dexr_ros.nodes.messages import to_f32
from graph_helpers import close_nodes, make_graph

pytestmark = pytest.mark.ros


def test_state_refusals_per_reason_and_the_current_p(ros_context, executor, spin_until,
                                                     tmp_path):
    # Unsigned, so that the refusal below is for its actor id, not for its missing tag.
    nodes = make_graph(ros_context, executor, tmp_path / 'run', key_dir=None,
                       policy_extra={'truncation_decay_steps': 100, 'truncation_p_final': 0.001})
    learner, policy, sim = nodes
    probe = rclpy.create_node('probe', context=ros_context)
    executor.add_node(probe)
    latest = {}
    probe.create_subscription(DiagnosticArray, '/diagnostics', lambda m: latest.update(
        {s.hardware_id: s for s in m.status}), 50)
    try:
        spin_until(lambda: {'/learner', '/policy', '/sim'} <= set(latest), 20.0,
                   'diagnostics from all three nodes')
        spin_until(lambda: policy.policy.schedule.p < 0.1, 60.0, 'some steps (p decays)')
        bad = Transition(actor_id=7, actor_steps=1, reward=0.0)
        bad.observation, bad.next_observation = to_f32(np.zeros(4)), to_f32(np.zeros(4))
        bad.action = to_f32(np.zeros(2))
        probe.create_publisher(Transition, 'transition', 10).publish(bad)

        def values(name):
            return {kv.key: kv.value for kv in latest[name].values}
        spin_until(lambda: any('actor id 7' in v for v in values('/learner').values()), 20.0,
                   'the refusal in the learner diagnostics')
        lv = values('/learner')
        # In one process nothing is lost: lockstep holds the sim until the learner takes it.
        assert int(lv['received']) > 0 and int(lv['refused']) >= 1 and int(lv['lost']) == 0
        assert latest['/learner'].level in (DiagnosticStatus.OK, DiagnosticStatus.WARN)
        spin_until(lambda: float(values('/policy')['truncation p (current)']) < 0.1, 20.0,
                   'the decayed p in the policy diagnostics')
        # The parameter says what was set; the diagnostics say where the schedule is now.
        assert policy.get_parameter('truncation_p').value == 0.1
        # lockstep: the sim runs at most max_lag steps ahead of what the learner processed
        sv = values('/sim')
        assert int(sv['actor steps']) > 0 and 0 <= int(sv['lag']) <= sim.max_lag
    finally:
        close_nodes((*nodes, probe))
