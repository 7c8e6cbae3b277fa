"""Runtime parameters through the set_parameters service, as `ros2 param set` sends them."""
import copy

import pytest
import torch
import rclpy
from dexr_msgs.msg import Action, LearnerStatus
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from dexr_ros.records.host import auto_precision
from graph_helpers import close_nodes, make_graph, set_param

pytestmark = pytest.mark.ros


@pytest.fixture
def graph(ros_context, executor, tmp_path):
    nodes = make_graph(ros_context, executor, tmp_path / 'run')
    probe = rclpy.create_node('probe', context=ros_context)
    executor.add_node(probe)
    actions, statuses = [], []
    probe.create_subscription(Action, 'action', actions.append, 100)
    probe.create_subscription(LearnerStatus, 'learner_status', statuses.append, QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    yield nodes, probe, actions, statuses
    for node in (*nodes, probe):
        node.close() if hasattr(node, 'close') else None
        node.destroy_node()


def next_episode_phases(actions, spin_until, horizon=40):
    """The phases of every step of the first episode that starts after this call."""
    start = len(actions)
    spin_until(lambda: any(a.step == 0 for a in actions[start:]), 30.0, 'a new episode')
    first = next(i for i in range(start, len(actions)) if actions[i].step == 0)
    episode = actions[first].episode
    spin_until(lambda: any(a.episode == episode + 1 for a in actions[first:]), 30.0,
               'the end of that episode')
    steps = {a.step: a.phase for a in actions[first:] if a.episode == episode}
    assert sorted(steps) == list(range(horizon))
    return set(steps.values())


def test_truncation_p_one_gives_int_and_zero_gives_ext(graph, executor, spin_until):
    (learner, policy, sim), probe, actions, _ = graph
    result = set_param(probe, executor, spin_until, 'policy', 'truncation_p', 1.0)
    assert result.successful, result.reason
    assert next_episode_phases(actions, spin_until) == {Action.PHASE_INT}
    assert set_param(probe, executor, spin_until, 'policy', 'truncation_decay_steps', 0).successful
    assert set_param(probe, executor, spin_until, 'policy', 'truncation_p', 0.0).successful
    assert next_episode_phases(actions, spin_until) == {Action.PHASE_EXT}


def test_out_of_range_values_are_refused_with_a_reason(graph, executor, spin_until):
    (learner, policy, sim), probe, _, _ = graph
    for node, name, value in (('policy', 'truncation_p', 1.5),
                              ('policy', 'truncation_decay_steps', -5),
                              ('policy', 'truncation_decay_start', 2.5),
                              ('policy', 'truncation_p_final', -0.5), ('learner', 'beta', -1.0)):
        result = set_param(probe, executor, spin_until, node, name, value)
        assert not result.successful and result.reason, (name, value)
    assert policy.policy.schedule.p == 0.1 and policy.get_parameter('truncation_p').value == 0.1
    assert learner.learner.beta == 1.0
    result = set_param(probe, executor, spin_until, 'learner', 'algorithm', 'td3')
    assert not result.successful and 'read-only' in result.reason
    assert learner.get_parameter('algorithm').value == 'dexr'
    # precision: 'auto' unless given, decided for this host (issue 31, goal 3)
    assert learner.get_parameter('precision').value == 'auto'
    assert getattr(learner.learner, 'precision', 'fp32') == auto_precision('cpu')


def test_beta_change_is_reported_and_takes_what_users_type(graph, executor, spin_until):
    (learner, policy, sim), probe, _, statuses = graph
    # `ros2 param set /learner beta 10000` sends an integer...
    result = set_param(probe, executor, spin_until, 'learner', 'beta', 10000,
                       Parameter.Type.INTEGER)
    assert result.successful, result.reason
    spin_until(lambda: statuses and statuses[-1].beta == 10000.0, 20.0, 'beta in the status')
    assert learner.get_parameter('beta').value == 10000.0
    # It reached what the next update reads: the learner as the parameter left it, against a
    # copy told the old beta, on one batch from its buffer: int's target differs by exactly
    # (10000 - 1) x the bonus, ext's not at all (the executor is idle between spins).
    spin_until(lambda: learner.learner.updates > 0, 60.0, 'training')
    now = copy.deepcopy(learner.learner)
    before = copy.deepcopy(now)
    before.set_beta(1.0)
    batch = learner.buffer.sample(learner.cfg.agent.td3.batch_size)
    torch.manual_seed(5)
    old = before.update(batch)
    torch.manual_seed(5)
    new = now.update(batch)
    bonus = float(old['intrinsic_reward'])
    assert bonus > 0
    assert float(new['int/target']) - float(old['int/target']) == \
        pytest.approx(9999.0 * bonus, rel=1e-3)
    assert float(new['ext/target']) == float(old['ext/target'])
    # ...and `1e-3` arrives as a string.
    result = set_param(probe, executor, spin_until, 'learner', 'beta', '1e-3',
                       Parameter.Type.STRING)
    assert result.successful, result.reason
    spin_until(lambda: statuses[-1].beta == 0.001, 20.0, 'beta 0.001 in the status')
    result = set_param(probe, executor, spin_until, 'learner', 'beta', 'lots',
                       Parameter.Type.STRING)
    assert not result.successful and learner.learner.beta == 0.001


def test_the_decay_window_takes_whole_steps_as_users_type_them(graph, executor, spin_until):
    (learner, policy, sim), probe, _, _ = graph
    # `ros2 param set /policy truncation_decay_steps 1e5` sends the string '1e5'...
    result = set_param(probe, executor, spin_until, 'policy', 'truncation_decay_steps', '1e5',
                       Parameter.Type.STRING)
    assert result.successful, result.reason
    assert policy.get_parameter('truncation_decay_steps').value == 100_000
    assert policy.policy.schedule.end == 100_000
    # ...50000.0 a double; a fraction of a step is refused and changes nothing.
    assert set_param(probe, executor, spin_until, 'policy', 'truncation_decay_steps', 50000.0,
                     Parameter.Type.DOUBLE).successful
    assert policy.policy.schedule.end == 50_000
    result = set_param(probe, executor, spin_until, 'policy', 'truncation_decay_steps', 0.5,
                       Parameter.Type.DOUBLE)
    assert not result.successful and policy.policy.schedule.end == 50_000


def test_the_learner_node_trains_in_bf16_when_asked(ros_context, executor, spin_until,
                                                    tmp_path):
    nodes = make_graph(ros_context, executor, tmp_path / 'run',
                       learner_extra={'precision': 'bf16'})
    learner = nodes[0]
    try:
        spin_until(lambda: learner.learner.updates > 10, 60.0, 'bf16 updates')
        assert learner.learner.low is not None and learner.learner.precision == 'bf16'
        assert all(p.dtype.is_floating_point and p.dtype.itemsize == 4
                   for p in learner.learner.critic.parameters())     # fp32 masters
    finally:
        close_nodes(nodes)


def test_the_bringup_gives_the_policy_node_the_learners_layernorm_trunk(ros_context):
    """The trunk has no weights of its own, so the weights topic cannot carry it: a policy
    node without it would refuse every packet (its layer names differ). The bringup copies
    it from the learner's section, and the node builds it on the actors it is for."""
    from dexr_ros.core.config import ActorLossConfig, AgentConfig, RunConfig
    from dexr_ros.nodes.policy import PolicyNode
    from dexr_ros.supervisor.params import node_sections
    from graph_helpers import overrides
    cfg = RunConfig(task='PointMaze-MediumUMaze', agent=AgentConfig(
        algorithm='dexr', actor=ActorLossConfig(trunk='layernorm', agents='int')))
    given = node_sections(cfg, {}, actors=1)['policy']
    assert (given['actor_trunk'], given['actor_remedy_on']) == ('layernorm', 'int')
    keep = ('task', 'seed', 'algorithm', 'actor_trunk', 'actor_remedy_on')
    for params, expected in (({k: given[k] for k in keep}, {'ext': False, 'int': True}),
                             ({k: given[k] for k in keep[:3]}, {'ext': False, 'int': False})):
        node = PolicyNode(context=ros_context, parameter_overrides=overrides(
            {**params, 'hidden': [8, 8]}))
        try:
            assert {name: any(isinstance(m, torch.nn.LayerNorm) for m in actor.net)
                    for name, actor in node.actors.items()} == expected
        finally:
            node.destroy_node()
