"""Training through standard topics: the learner and policy drive the MuJoCo stand-in robot
(joint_states / commands / reset) through the robot adapter, and the rewards they learn from
are the robot's own env's, episode for episode."""
import pytest
from std_msgs.msg import Float64

from dexr_msgs.msg import EpisodeSummary
from dexr_ros.nodes import qos
from dexr_ros.security.auth import create_run_keys, write_actor_keys
from graph_helpers import close_nodes, overrides

pytestmark = pytest.mark.ros


def test_the_learner_trains_through_joint_states_and_commands(ros_context, executor, spin_until,
                                                              tmp_path):
    import rclpy
    from dexr_ros.nodes.learner import LearnerNode
    from dexr_ros.nodes.policy import PolicyNode
    from dexr_ros.standin.robot import RobotNode
    from dexr_ros.nodes.robot_adapter import RobotAdapterNode
    keys = str(write_actor_keys(create_run_keys(tmp_path / 'keys'), [0]))
    common = {'task': 'Hopper', 'seed': 0, 'key_dir': keys}
    learner = LearnerNode(context=ros_context, parameter_overrides=overrides({
        **common, 'hidden': [16, 16], 'batch_size': 16, 'steps': 300, 'start_steps': 100,
        'eval_every': 0, 'weights_every': 10, 'log_every': 50, 'run_dir': str(tmp_path / 'r')}))
    policy = PolicyNode(context=ros_context, parameter_overrides=overrides({
        **common, 'hidden': [16, 16], 'start_steps': 100, 'truncation_p': 0.05}))
    adapter = RobotAdapterNode(context=ros_context, parameter_overrides=overrides({
        **common, 'resend_period': 0.5}))
    robot = RobotNode(context=ros_context, parameter_overrides=overrides({
        'task': 'Hopper', 'seed': 0, 'episodes': 'external', 'lockstep': True}))
    watcher = rclpy.create_node('watcher', context=ros_context)
    robot_returns, summaries = [], []
    watcher.create_subscription(Float64, 'episode_return', lambda m: robot_returns.append(m.data),
                                10)
    watcher.create_subscription(EpisodeSummary, 'episode', summaries.append, qos.EVENTS)
    nodes = (learner, policy, adapter, robot, watcher)
    for n in nodes:
        executor.add_node(n)
    try:
        spin_until(lambda: learner.done, 240.0, 'the 300-step budget')
        assert learner.learner.updates == 200 and learner.lost == 0
        assert learner.reject.total == 0 and adapter.reject.total == 0
        assert policy.version >= 10                          # weights flowed back
        spin_until(lambda: len(robot_returns) >= len(summaries) >= 3, 20.0,
                   'three episodes on both sides')
        # Hopper falls within 1000 steps: every episode ended by termination on both sides,
        # the adapter's reward (the task's code on the reported state) the robot env's.
        for summary, robot_return in zip(summaries, robot_returns):
            assert summary.length < 1000
            assert summary.episode_return == pytest.approx(robot_return, abs=1e-9)
        assert robot.steps == adapter.actor_steps            # one robot step per env step
    finally:
        close_nodes(nodes)


def test_a_step_the_robot_never_answers_is_abandoned_and_the_robot_reset(ros_context, executor,
                                                                         spin_until):
    """A robot that restarts mid-episode (here: one that ignores commands until reset, as a
    restarted stand-in does) leaves the adapter's step unanswered: the adapter drops it with
    its episode, resets the robot and goes on."""
    import rclpy
    from dexr_ros.nodes.policy import PolicyNode
    from dexr_ros.standin.robot import RobotNode
    from dexr_ros.nodes.robot_adapter import ABANDON_AFTER, RobotAdapterNode
    common = {'task': 'Hopper', 'seed': 0}
    policy = PolicyNode(context=ros_context, parameter_overrides=overrides({
        **common, 'hidden': [16, 16], 'start_steps': 1000}))
    adapter = RobotAdapterNode(context=ros_context, parameter_overrides=overrides({
        **common, 'resend_period': 0.2, 'lockstep': False}))
    robot = RobotNode(context=ros_context, parameter_overrides=overrides({
        **common, 'episodes': 'external', 'lockstep': True}))
    learner_stub = rclpy.create_node('learner_stub', context=ros_context)
    learner_stub.create_subscription(EpisodeSummary, 'episode', lambda m: None, qos.EVENTS)
    from dexr_msgs.msg import Transition
    learner_stub.create_subscription(Transition, 'transition', lambda m: None, qos.TRANSITION)
    nodes = (policy, adapter, robot, learner_stub)
    for n in nodes:
        executor.add_node(n)
    try:
        spin_until(lambda: adapter.actor_steps >= 5, 60.0, 'the adapter stepping the robot')
        robot.reset_to = None           # "restarted": it takes no command until a reset
        steps = adapter.actor_steps
        spin_until(lambda: adapter.abandoned == 1, 10.0 + ABANDON_AFTER * 0.2,
                   'the unanswered step abandoned')
        assert adapter.episode >= 1
        spin_until(lambda: adapter.actor_steps >= steps + 5, 60.0, 'stepping again after it')
    finally:
        close_nodes(nodes)


@pytest.mark.slow
def test_the_bringup_trains_through_a_robot_world(tmp_path, ros_domain_id, ros_context,
                                                  executor, spin_until):
    """`bringup --world robot`: the stand-in robot and the adapter in the sim's place train a
    few hundred steps to the budget through joint_states and commands (issue 43)."""
    import yaml
    from dexr_ros.records.checkpoints import load_checkpoint
    from test_bringup import processes_mentioning, run_bringup
    import rclpy
    from std_msgs.msg import Float64MultiArray
    probe = rclpy.create_node('probe', context=ros_context)
    executor.add_node(probe)
    commands = []           # what the adapter sent the robot: the actions, through its topic
    probe.create_subscription(Float64MultiArray, 'commands', commands.append, 100)
    config, out = tmp_path / 'config.yaml', tmp_path / 'run'
    config.write_text(yaml.safe_dump({
        'learner': {'ros__parameters': {'task': 'Hopper', 'algorithm': 'dexr',
                                        'hidden': [16, 16], 'batch_size': 16, 'steps': 300,
                                        'start_steps': 100, 'eval_every': 0,
                                        'weights_every': 20, 'log_every': 50, 'threads': 1}},
        'policy': {'ros__parameters': {'truncation_p': 0.05}}}))
    code, output = run_bringup(spin_until, config, out, '--world', 'robot')
    assert code == 0, output[-3000:]
    assert load_checkpoint(out / 'checkpoint.pt')['env_steps'] == 300
    logs = {p.stem: p.read_text() for p in (out / 'logs').glob('*.log')}
    assert 'robot' in logs, sorted(logs)                  # the stand-in robot ran
    params = yaml.safe_load((out / 'params' / 'robot.yaml').read_text())
    assert params['/**']['ros__parameters']['episodes'] == 'external'
    assert len(commands) >= 100 and len(commands[-1].data) == 3       # Hopper's 3 actuators
    assert not processes_mentioning(str(out))
    probe.destroy_node()
