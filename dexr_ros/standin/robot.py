"""robot node: a MuJoCo task standing in for a robot driven by ros2_control.

It publishes sensor_msgs/JointState on `joint_states` (every joint's position, velocity and
actuator effort, by name, stamped with simulated time) and applies the std_msgs/
Float64MultiArray it receives on `commands` (one value per actuated joint, in the sidecar's
order) to the actuators: `command_units` effort (N m, divided by the actuator's gear) or action
(MuJoCo's ctrl). In `lockstep` it steps once per command and then publishes the new state, so
a policy sees every step (a test's exact replay, or training); otherwise it steps in real time
at the task's control period with the newest command. Reward and termination come from the core
task (the same env the runner trains on): each episode's return goes out on `episode_return`
(std_msgs/Float64), and the env resets with seed `seed`, `seed` + 1, ... With `episodes:
external` (training through these topics: nodes/robot_adapter.py) it never resets on its own:
it publishes the episode's last state and resets when told on `reset` (std_msgs/UInt64: the
episode's number in the low 32 bits, reset seed `seed` + it; the asker's session above), as a
harness or an operator resets a real robot, and takes no command before its first reset.
"""
import time

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, UInt64

from ..core.tasks import make_task
from ..deployment.sidecar import COMMAND_UNITS, action_of_command
from ..nodes.params import bool_param, coerce_yaml_numbers, float_param, int_param, str_param, \
    task_param
from ..nodes.spin import run_node


class RobotNode(Node):
    def __init__(self, **kwargs):
        import mujoco
        super().__init__('robot', **kwargs)
        coerce_yaml_numbers(self)
        self.task = task_param(self, 'Hopper')
        self.seed = int_param(self, 'seed', 0, 'reset seed of the first episode (then +1 each)')
        self.lockstep = bool_param(self, 'lockstep', True, 'one step per command (else real '
                                   'time at the control period)')
        self.units = str_param(self, 'command_units', 'effort', 'what a command value is',
                               COMMAND_UNITS)
        self.episodes_mode = str_param(self, 'episodes', 'auto', 'auto: reset when the task '
                                       'ends an episode; external: only when told on reset',
                                       ('auto', 'external'))
        self.resend = float_param(self, 'resend_period', 0.5, 'lockstep: republish the state '
                                  'after this many seconds without a command', 0.01, 60.0,
                                  read_only=True)
        self.env = make_task(self.task)
        u = self.env.unwrapped
        self.model, self.data, self.dt = u.model, u.data, float(u.dt)
        m = self.model
        self.names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)]
        self.qpos_index, self.qvel_index = m.jnt_qposadr.copy(), m.jnt_dofadr.copy()
        self.gear = m.actuator_gear[:, 0].copy()
        self.low, self.high = self.env.action_space.low, self.env.action_space.high
        self.state_pub = self.create_publisher(JointState, 'joint_states', 10)
        self.return_pub = self.create_publisher(Float64, 'episode_return', 10)
        self.create_subscription(Float64MultiArray, 'commands', self.on_command, 10)
        self.create_subscription(UInt64, 'reset', self.on_reset, 10)
        self.reset_to = None       # external episodes: the episode number last reset to
        self.episodes, self.steps = 0, 0
        self._reset()
        self.command = np.zeros(m.nu)
        self.last_publish = time.monotonic()
        self.refused = 0
        period = self.resend / 2 if self.lockstep else self.dt
        self.create_timer(period, self.on_timer)
        if self.episodes_mode == 'auto':
            self.publish_state()   # external: the first state answers the first reset
        self.get_logger().info(f'robot: {self.task}, {len(self.names)} joints, '
                               f'{m.nu} actuators, {"lockstep" if self.lockstep else "real time"}'
                               f', dt {self.dt * 1000:g} ms')

    def _reset(self):
        self.env.reset(seed=self.seed + self.episodes)
        self.ep_return = 0.0

    def on_command(self, msg):
        values = np.asarray(msg.data, np.float64)
        if values.shape != (self.model.nu,) or not np.isfinite(values).all():
            self.refused += 1
            self.get_logger().warning(f'refused a command of {values.shape[0]} values (expected '
                                      f'{self.model.nu}, finite)', throttle_duration_sec=1.0)
            return
        if self.episodes_mode == 'external' and self.reset_to is None:
            return      # a restarted robot steps nobody's episode before it is reset
        self.command = action_of_command(self.gear, values, self.units)
        if self.lockstep:
            self.step()

    def on_timer(self):
        if not self.lockstep:
            if self.episodes_mode == 'auto' or self.reset_to is not None:
                self.step()
        elif time.monotonic() - self.last_publish > self.resend and not (
                self.episodes_mode == 'external' and self.reset_to is None):
            self.publish_state()      # the deploy node may have missed it

    def step(self):
        action = np.clip(self.command, self.low, self.high).astype(np.float32)
        _, reward, term, trunc, _ = self.env.step(action)
        self.ep_return += float(reward)
        self.steps += 1
        if term or trunc:
            self.return_pub.publish(Float64(data=self.ep_return))
            self.episodes += 1
            if self.episodes_mode == 'auto':
                self._reset()
        self.publish_state()

    def on_reset(self, msg):
        # The request's low 32 bits are the episode number (reset seed `seed` + it); the high
        # ones the asking adapter's session, so a restarted adapter's episode 0 is a new reset.
        if self.episodes_mode == 'external' and msg.data != self.reset_to:
            self.reset_to = int(msg.data)
            self.env.reset(seed=self.seed + (self.reset_to & 0xFFFFFFFF))
            self.ep_return = 0.0
        self.publish_state()      # a repeated request (ours was lost) gets the state again

    def publish_state(self):
        msg = JointState(name=self.names)
        sim_time = self.steps * self.dt
        msg.header.stamp.sec = int(sim_time)
        msg.header.stamp.nanosec = int(round((sim_time - int(sim_time)) * 1e9))
        msg.position = [float(x) for x in self.data.qpos[self.qpos_index]]
        msg.velocity = [float(x) for x in self.data.qvel[self.qvel_index]]
        msg.effort = [float(x) for x in self.data.qfrc_actuator[self.qvel_index]]
        self.state_pub.publish(msg)
        self.last_publish = time.monotonic()

    def close(self):
        self.env.close()


def main(args=None):
    return run_node(RobotNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
