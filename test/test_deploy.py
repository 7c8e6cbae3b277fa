"""Out of the lab: export a run's actor to ONNX (equal to torch), deploy it with onnxruntime on
sensor_msgs/JointState in and std_msgs/Float64MultiArray out, onto the MuJoCo stand-in robot."""
import csv
import subprocess
import sys
import time

import pytest
import rclpy
import yaml
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

from dexr_ros.deployment.export import export, max_difference, policy_graph, probe_observations
from dexr_ros.deployment.sidecar import SidecarError, load_sidecar
from dexr_ros.train import main as train_main

HOPPER_JOINTS = ['rootx', 'rootz', 'rooty', 'thigh_joint', 'leg_joint', 'foot_joint']


def trained(tmp_path, algorithm, steps=300, seed=0):
    out = tmp_path / algorithm
    args = ['--task', 'Hopper', '--algorithm', algorithm, '--steps', str(steps),
            '--eval-every', str(steps), '--eval-episodes', '1', '--threads', '1',
            '--seed', str(seed), '--no-progress', '--out', str(out)]
    if algorithm != 'eipo':
        args += ['--start-steps', '100', '--hidden', '16', '16', '--intrinsic-hidden', '16', '16']
    assert train_main(args) == 0
    return out


@pytest.mark.parametrize('algorithm,steps', [('dexr', 300), ('td3', 300), ('exp', 300),
                                             ('derl', 300), ('eipo', 2048)])
def test_the_onnx_model_equals_the_torch_actor(tmp_path, algorithm, steps):
    run = trained(tmp_path, algorithm, steps)
    side = yaml.safe_load(export(run).read_text())
    assert side['task'] == 'Hopper' and side['algorithm'] == algorithm
    assert side['checkpoint_step'] == steps and side['control_period_s'] == pytest.approx(0.008)
    assert [a['joint'] for a in side['action']] == ['thigh_joint', 'leg_joint', 'foot_joint']
    assert [e['joint'] for e in side['observation'] if e['field'] == 'velocity'] == HOPPER_JOINTS
    graph = policy_graph(run)[0]
    obs = probe_observations(1000, 11, seed=7)        # not the observations export checked
    assert max_difference(run / 'policy' / 'policy.onnx', graph, obs) <= 1e-5
    assert load_sidecar(run / 'policy')['onnx']['sha256'] == side['onnx']['sha256']


def test_a_changed_model_or_an_unknown_task_is_refused(tmp_path):
    run = trained(tmp_path, 'td3', 200)
    export(run)
    model = run / 'policy' / 'policy.onnx'
    model.write_bytes(model.read_bytes()[:-1] + b'\0')
    with pytest.raises(SidecarError, match='sha256'):
        load_sidecar(run / 'policy')
    maze = tmp_path / 'maze'
    assert train_main(['--task', 'PointMaze-MediumUMaze', '--algorithm', 'td3', '--steps', '100',
                       '--start-steps', '50', '--eval-every', '100', '--eval-episodes', '1',
                       '--hidden', '8', '8', '--no-progress', '--out', str(maze)]) == 0
    proc = subprocess.run([sys.executable, '-m', 'dexr_ros.export', str(maze)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and 'no joint_states topic carries' in proc.stderr


def test_the_deploy_node_imports_no_torch():
    code = ('import sys, dexr_ros.nodes.deploy, dexr_ros.deploy\n'
            'print(sorted(m for m in sys.modules if m.split(".")[0] == "torch"))')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == '[]'


def _nodes(ros_context, executor, policy_dir, seed, **deploy_params):
    from dexr_ros.nodes.deploy import DeployNode
    from dexr_ros.standin.robot import RobotNode
    from graph_helpers import overrides
    robot = RobotNode(context=ros_context, parameter_overrides=overrides(
        {'task': 'Hopper', 'seed': seed, 'lockstep': True, 'resend_period': 0.2}))
    deploy = DeployNode(context=ros_context, parameter_overrides=overrides(
        {'policy_dir': str(policy_dir), **deploy_params}))
    probe = rclpy.create_node('probe', context=ros_context)
    for node in (robot, deploy, probe):
        executor.add_node(node)
    return robot, deploy, probe


@pytest.mark.ros
def test_a_deployed_policy_returns_what_the_checkpoint_returned_in_process(
        tmp_path, ros_context, executor, spin_until):
    """Lockstep on the stand-in robot: the same episode as the run's own evaluation of the
    checkpoint (same reset seed), through JointState in and Float64MultiArray out."""
    from rclpy.lifecycle import TransitionCallbackReturn
    from dexr_ros.core.evaluation import eval_seed
    run = trained(tmp_path, 'dexr', 300, seed=3)
    export(run)
    evaluated = float(list(csv.DictReader(open(run / 'evaluations.csv')))[-1]['mean_return'])
    # A watchdog's safe command would step the lockstep robot too: on a loaded machine a state
    # can take longer than the default 100 ms, so the watchdog waits longer here.
    robot, deploy, probe = _nodes(ros_context, executor, run / 'policy', eval_seed(3),
                                  lockstep=True, watchdog_ms=20_000.0)
    returns = []
    probe.create_subscription(Float64, 'episode_return', lambda m: returns.append(m.data), 10)
    try:
        assert deploy.trigger_configure() == TransitionCallbackReturn.SUCCESS
        spin_until(lambda: getattr(deploy, 'latest_names', None), 10.0, 'joint states')
        assert deploy.trigger_activate() == TransitionCallbackReturn.SUCCESS
        spin_until(lambda: returns, 60.0, 'one episode through the standard topics')
        # float32 ONNX against float32 torch (<= 1e-5 per action, ~1e-7 here) over an episode
        # of a falling hopper: the same return to 1e-3 relative.
        assert returns[0] == pytest.approx(evaluated, rel=1e-3)
        # One command per step (the next episode's first may be on its way).
        assert deploy.counts['commands'] - robot.steps in (0, 1)
        assert deploy.counts['watchdog trips'] == 0
        assert deploy.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
    finally:
        for node in (deploy, robot, probe):
            node.destroy_node()


@pytest.mark.ros
def test_a_missing_joint_refuses_activation_and_stale_states_get_the_safe_command(
        tmp_path, ros_context, executor, spin_until):
    from rclpy.lifecycle import TransitionCallbackReturn
    from dexr_ros.nodes.deploy import DeployNode
    from graph_helpers import overrides
    run = trained(tmp_path, 'td3', 200)
    export(run)
    deploy = DeployNode(context=ros_context, parameter_overrides=overrides(
        {'policy_dir': str(run / 'policy'), 'watchdog_ms': 150.0, 'rate_hz': 50.0}))
    probe = rclpy.create_node('probe', context=ros_context)
    for node in (deploy, probe):
        executor.add_node(node)
    states = probe.create_publisher(JointState, 'joint_states', 10)
    commands = []
    probe.create_subscription(Float64MultiArray, 'commands', lambda m: commands.append(
        list(m.data)), 50)

    def publish(names):
        states.publish(JointState(name=names, position=[0.1] * len(names),
                                  velocity=[0.0] * len(names)))
    try:
        assert deploy.trigger_configure() == TransitionCallbackReturn.SUCCESS
        spin_until(lambda: states.get_subscription_count() > 0, 10.0, 'the deploy node')
        publish(['rootx', 'rootz', 'rooty', 'thigh_joint', 'leg_joint', 'extra'])  # no foot
        spin_until(lambda: getattr(deploy, 'latest_names', None), 10.0, 'the joint state')
        assert deploy.trigger_activate() == TransitionCallbackReturn.FAILURE
        assert not deploy.active and not commands
        for _ in range(3):                    # extra joints are ignored
            publish(HOPPER_JOINTS + ['extra'])
            spin_until(lambda: deploy.counts['joint states'] > 0, 10.0, 'a full joint state')
        # Its control timer's ticks, counted: silence is proven over ticks it took, not time.
        ticks = [0]
        on_tick = deploy.on_tick

        def counted_tick():
            ticks[0] += 1
            on_tick()
        deploy.on_tick = counted_tick           # before activate, which makes the timer
        assert deploy.trigger_activate() == TransitionCallbackReturn.SUCCESS
        spin_until(lambda: deploy.counts['commands'] >= 1, 10.0, 'a command')
        # No joint state any more: after 150 ms one safe command (zeros), then silence.
        spin_until(lambda: deploy.counts['watchdog trips'] == 1 and commands[-1] == [0.0] * 3,
                   10.0, 'the watchdog and its safe command (zeros)')
        sent, tick_at_trip = deploy.counts['commands'], ticks[0]
        spin_until(lambda: ticks[0] >= tick_at_trip + 10, 10.0, 'ten more control ticks')
        assert deploy.counts['commands'] == sent      # ten ticks, no command: it stopped
        assert deploy.counts['safe commands'] == 1    # and sent the safe one only once
        assert deploy.diagnostic_values()['watchdog trips'] == 1
    finally:
        for node in (deploy, probe):
            node.destroy_node()


@pytest.mark.ros
def test_ctrl_c_sends_the_safe_command_before_the_node_goes(tmp_path, ros_context, executor,
                                                            spin_until):
    """A controller keeps applying the last effort: stopping must leave zeros behind."""
    import os
    import signal
    run = trained(tmp_path, 'td3', 200)
    export(run)
    probe = rclpy.create_node('probe', context=ros_context)
    executor.add_node(probe)
    states = probe.create_publisher(JointState, 'joint_states', 10)
    commands = []
    probe.create_subscription(Float64MultiArray, 'commands', lambda m: commands.append(
        list(m.data)), 50)
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    # Its output to a file, not a pipe nobody reads: a node that logs more than a pipe holds
    # (a loaded machine's warnings) would block on the write and never stop.
    log = open(tmp_path / 'deploy.log', 'w')
    proc = subprocess.Popen([sys.executable, '-m', 'dexr_ros.deploy', str(run / 'policy'),
                             '--ros-args', '-p', 'watchdog_ms:=5000.0'], env=env,
                            stdout=log, stderr=subprocess.STDOUT, text=True)
    try:
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState
        client = probe.create_client(ChangeState, '/deploy/change_state')
        spin_until(client.service_is_ready, 60.0, 'the deploy node')
        spin_until(lambda: states.get_subscription_count() > 0, 20.0, 'its subscription')
        def change(transition):
            future = client.call_async(ChangeState.Request(transition=Transition(id=transition)))
            spin_until(future.done, 20.0, 'the transition')
            return future.result().success

        assert change(Transition.TRANSITION_CONFIGURE)
        # Activation is refused until a joint state has arrived: offer one and ask again
        # until it is taken (a failed activate leaves the node inactive, so asking is safe).
        deadline = time.monotonic() + 30.0
        while True:
            states.publish(JointState(name=HOPPER_JOINTS, position=[0.1] * 6,
                                      velocity=[0.0] * 6))
            if change(Transition.TRANSITION_ACTIVATE):
                break
            assert time.monotonic() < deadline, 'activation refused for 30 s of joint states'

        def commanding():
            # A state every spin until the node commands (not a fixed burst that a slow
            # match of the commands topic could outlast).
            states.publish(JointState(name=HOPPER_JOINTS, position=[0.1] * 6,
                                      velocity=[0.0] * 6))
            return bool(commands) and any(v != 0.0 for v in commands[-1])
        spin_until(commanding, 30.0, 'commands')
        proc.send_signal(signal.SIGINT)
        spin_until(lambda: proc.poll() is not None and commands[-1] == [0.0] * 3, 60.0,
                   'the node to stop with the safe command')
        assert proc.returncode == 0, (tmp_path / 'deploy.log').read_text()[-2000:]
    finally:
        if proc.poll() is None:
            proc.kill()
        log.close()
        probe.destroy_node()
