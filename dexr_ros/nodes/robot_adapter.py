"""robot adapter: actor i's sim in the step protocol, over a robot's standard topics.

A second way to train (docs/deploy.md, "Training through standard topics"): where the sim node
steps an env itself, this node drives a robot that answers each command with one joint state
(lockstep: the MuJoCo stand-in, standin/robot.py, or a driver doing the same; a robot streaming
states at its own rate would need a timed step, not built) through `joint_states`
(sensor_msgs/JointState) and `commands`
(std_msgs/Float64MultiArray, one value per actuated joint: the deploy node's units), and resets
it on `reset` (std_msgs/UInt64, the episode's number). The learner and policy see an ordinary
sim: Observation -> Action -> Transition, lockstep, re-sends, signatures.

One step: the policy's action goes out as a command; the next joint state that differs from
the last one used (a re-published state is a repeat) ends the step; its observation, reward and
termination come from the task's own env code in that state (core.measured_step), and the
episode is truncated at the task's horizon as the sim's env is. After an episode this node asks
for a reset and takes the first new state as the next episode's first observation. Commands
are not re-sent (a lockstep robot would step twice): a step the robot has not answered within
ABANDON_AFTER re-send periods (it restarted, or the command was lost) is dropped with its
episode, counted, and the robot is reset.
"""
import secrets
import time

import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, UInt64

from ..core.measured_step import MeasuredStep
from ..deployment.sidecar import COMMAND_UNITS
from .params import str_param
from .sim import SimNode
from .spin import run_node

ABANDON_AFTER = 4


class RobotAdapterNode(SimNode):
    def make_world(self, horizon):
        self.units = str_param(self, 'command_units', 'effort', 'what a command value is (as '
                               "the robot's controller takes it)", COMMAND_UNITS)
        self.measured = MeasuredStep(self.task, horizon)
        self.env = self.measured.env          # spaces and the task's own functions
        self.gear = self.env.unwrapped.model.actuator_gear[:, 0].copy()
        self.command_pub = self.create_publisher(Float64MultiArray, 'commands', 10)
        self.reset_pub = self.create_publisher(UInt64, 'reset', 10)
        self.create_subscription(JointState, 'joint_states', self.on_joint_state, 10)
        self.last_state = None        # (stamp, qpos, qvel) of the last state used
        self.pending = None           # (msg, action, x before) of a step awaiting its state
        self.resetting = None         # the episode number of a reset asked for, until its state
        self.reset_sent = 0.0
        self.session = secrets.randbits(31) << 32    # this process's resets are new ones
        self.abandoned = 0
        self.create_timer(0.25, self.on_robot_timer)

    def first_observation(self, seed):
        self.request_reset(0)
        return None

    def request_reset(self, episode):
        self.resetting = episode
        self.reset_pub.publish(UInt64(data=self.session | (int(episode) & 0xFFFFFFFF)))
        self.reset_sent = time.monotonic()

    def next_episode(self):
        self.request_reset(self.episode)

    def apply(self, msg, action):
        self.pending = (msg, action, float(self.last_state[1][0]))
        self.command_sent = time.monotonic()
        self.send_command(action)

    def send_command(self, action):
        values = np.asarray(action, np.float64)
        if self.units == 'effort':
            values = values * self.gear
        self.command_pub.publish(Float64MultiArray(data=[float(v) for v in values]))

    def on_joint_state(self, msg):
        try:
            qpos, qvel = self.measured.state(msg.name, msg.position, msg.velocity)
        except ValueError as e:
            return self.reject('joint_states', str(e))
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        last = self.last_state
        if last is not None and last[0] == stamp and np.array_equal(last[1], qpos) \
                and np.array_equal(last[2], qvel):
            return                     # re-published: the robot waits for us
        if self.resetting is not None:
            self.resetting = None
            self.last_state = (stamp, qpos, qvel)
            self.obs = self.measured.observe(qpos, qvel)
            return self.offer_observation() if self.started else None
        if self.pending is None:
            return                     # a state nobody asked for (a robot running on its own)
        self.last_state = (stamp, qpos, qvel)
        msg, action, x_before = self.pending
        self.pending = None
        obs, reward, terminated = self.measured.step(x_before, qpos, qvel, action)
        truncated = not terminated and self.step + 1 >= self.measured.horizon
        self.complete(msg, action, obs, reward, terminated, truncated, {})

    def on_robot_timer(self):
        # A reset is asked again (the robot may have missed it; it answers a repeat with its
        # state). A command is not: a lockstep robot would step twice.
        now = time.monotonic()
        if self.resetting is not None and now - self.reset_sent > self.resend_period:
            self.request_reset(self.resetting)
        elif self.pending is not None and \
                now - self.command_sent > ABANDON_AFTER * self.resend_period:
            self.pending = None
            self.abandoned += 1
            self.get_logger().warning(f'the robot did not answer a command in '
                                      f'{ABANDON_AFTER * self.resend_period:g} s: episode '
                                      f'{self.episode} abandoned (no transition for that '
                                      'step), the robot reset')
            self.start_next_episode()

    def close(self):
        self.measured.close()


def main(args=None):
    return run_node(RobotAdapterNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
