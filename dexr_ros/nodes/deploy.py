"""deploy node: an exported policy on ros2_control's standard topics, with onnxruntime (no torch).

    python -m dexr_ros.deploy POLICY_DIR [--ros-args -r commands:=/effort_controller/commands ...]

A lifecycle node (managed with `ros2 lifecycle set /deploy configure|activate|deactivate`):
configure loads and checks the model and its sidecar (sha256, input and output sizes); activate
checks that the latest `joint_states` names every joint the policy reads (else it refuses, in one
line) and starts commanding; deactivate sends the safe command and stops. While active it
publishes std_msgs/Float64MultiArray on `commands` (a forward command controller's
`~/commands`: remap it) at `rate_hz` (default: the control period the policy was trained at),
computed from the newest sensor_msgs/JointState (matched by joint name; extra joints ignored),
actions clipped to their bounds. A watchdog sends the safe command (zeros, or the last command
held) and stops commanding when no joint state arrived for `watchdog_ms`; it commands again
from the next fresh one. `lockstep` commands once per arriving joint state instead of on a
timer (a simulated robot that steps on each command). Counts and latency (joint state in ->
command out) are on /diagnostics.
"""
import sys
import time
from collections import deque
from pathlib import Path

import numpy as np
from rclpy.lifecycle import Node as LifecycleNode
from rclpy.lifecycle import TransitionCallbackReturn
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ..deployment.sidecar import (COMMAND_UNITS, JointStateReader, SidecarError, command_of,
                                  load_sidecar)
from .diagnostics import Diagnostics
from .messages import RejectCounter
from .params import bool_param, coerce_yaml_numbers, float_param, int_param, str_param
from .spin import run_node

SAFE_COMMANDS = ('zeros', 'hold')


class DeployNode(LifecycleNode):
    def __init__(self, policy_dir='', **kwargs):
        super().__init__('deploy', **kwargs)
        coerce_yaml_numbers(self)
        self.policy_dir = str_param(self, 'policy_dir', policy_dir, 'folder with policy.onnx '
                                    'and policy.yaml (python -m dexr_ros.export)')
        self.rate_hz = float_param(self, 'rate_hz', 0.0, 'commands per second (0: the control '
                                   'period the policy was trained at)', 0.0, 10_000.0,
                                   read_only=True)
        self.watchdog_ms = float_param(self, 'watchdog_ms', 100.0, 'no joint state for this '
                                       'long: send the safe command and stop commanding',
                                       1.0, 60_000.0, read_only=True)
        self.safe = str_param(self, 'safe_command', 'zeros', 'what the watchdog and deactivate '
                              'send', SAFE_COMMANDS)
        self.units = str_param(self, 'command_units', 'effort', 'effort = gear x action '
                               "(N m), or action (the policy's output)", COMMAND_UNITS)
        self.threads = int_param(self, 'threads', 1, 'onnxruntime intra-op threads', 1, 256)
        self.lockstep = bool_param(self, 'lockstep', False, 'command once per joint state '
                                   'instead of at rate_hz')
        self.reject = RejectCounter(self.get_logger())
        self.session = self.sidecar = self.reader = None
        self.pub = self.timer = None
        self.latest = None            # (receive time, observation, stamp) of the newest state
        self.last_stamp = None
        self.last_command = None
        self.tripped = False          # the watchdog sent the safe command; waiting for states
        self.counts = {'commands': 0, 'safe commands': 0, 'watchdog trips': 0,
                       'joint states': 0}
        self.latency = deque(maxlen=2000)
        self.create_subscription(JointState, 'joint_states', self.on_joint_state, 10)
        self.diagnostics = Diagnostics(self, self.diagnostic_values, self.reject)

    # --- lifecycle --------------------------------------------------------------------------
    def on_configure(self, state):
        import onnxruntime as ort
        try:
            self.sidecar = load_sidecar(self.policy_dir)
            options = ort.SessionOptions()
            options.intra_op_num_threads = options.inter_op_num_threads = self.threads
            path = Path(self.policy_dir) / self.sidecar['onnx']['file']
            self.session = ort.InferenceSession(str(path), options,
                                                providers=['CPUExecutionProvider'])
            inp, out = self.session.get_inputs()[0], self.session.get_outputs()[0]
            if inp.shape[-1] != len(self.sidecar['observation']) or \
                    out.shape[-1] != len(self.sidecar['action']):
                raise SidecarError(f'the model maps {inp.shape[-1]} -> {out.shape[-1]} values, '
                                   f"the sidecar names {len(self.sidecar['observation'])} -> "
                                   f"{len(self.sidecar['action'])}")
        except (SidecarError, OSError) as e:
            self.get_logger().error(f'configure refused: {e}')
            return TransitionCallbackReturn.FAILURE
        except Exception as e:      # onnxruntime's own errors: a broken model file
            self.get_logger().error(f'configure refused: cannot load the model: {e}')
            return TransitionCallbackReturn.FAILURE
        self.input_name = inp.name
        self.reader = JointStateReader(self.sidecar)
        self.pub = self.create_lifecycle_publisher(Float64MultiArray, 'commands', 10)
        self.period = 1.0 / self.rate_hz if self.rate_hz > 0 else \
            float(self.sidecar['control_period_s'])
        self.get_logger().info(
            f"configured: {self.sidecar['task']} {self.sidecar['algorithm']} policy, "
            f"{len(self.sidecar['action'])} joints, every {self.period * 1000:.1f} ms"
            + (' (lockstep)' if self.lockstep else ''))
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state):
        names = getattr(self, 'latest_names', None)
        if names is None:
            self.get_logger().error('activate refused: no joint_states received yet')
            return TransitionCallbackReturn.FAILURE
        missing = self.reader.missing(names)
        if missing:
            self.get_logger().error(f'activate refused: joint_states lacks {", ".join(missing)}'
                                    ' (the policy reads them; see policy.yaml)')
            return TransitionCallbackReturn.FAILURE
        self.tripped = False
        if not self.lockstep:
            self.timer = self.create_timer(self.period, self.on_tick)
        else:
            self.timer = self.create_timer(self.watchdog_ms / 1000.0 / 2, self.check_watchdog)
        self.get_logger().info('active: commanding')
        result = super().on_activate(state)
        if self.lockstep and self.latest is not None:
            # The robot waits on the state it sent last: answer it now.
            self.latest = (time.monotonic(), *self.latest[1:])
            self.last_stamp = self.latest[2]
            self.command(self.latest)
        return result

    def on_deactivate(self, state):
        self._stop_timer()
        self.send_safe('deactivated')
        self.get_logger().info('inactive: safe command sent, not commanding')
        return super().on_deactivate(state)

    def on_cleanup(self, state):
        self._stop_timer()
        self.session = self.sidecar = self.reader = None
        if self.pub is not None:
            self.destroy_lifecycle_publisher(self.pub)
            self.pub = None
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state):
        if self.pub is not None and self.active:
            self.send_safe('shutting down')
        self._stop_timer()
        return TransitionCallbackReturn.SUCCESS

    @property
    def active(self):
        return self.timer is not None

    def _stop_timer(self):
        if self.timer is not None:
            self.destroy_timer(self.timer)
            self.timer = None

    # --- commanding -------------------------------------------------------------------------
    def on_joint_state(self, msg):
        self.latest_names = list(msg.name)
        if self.reader is None:
            return
        try:
            obs = self.reader.read(msg.name, msg.position, msg.velocity)
        except (KeyError, ValueError) as e:
            return self.reject('joint_states', str(e))
        # A re-sent state: the same stamp and the same values (a robot that stamps every state
        # alike is not taken for one that re-sends).
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec, obs.tobytes())
        if self.lockstep and self.active and stamp == self.last_stamp \
                and self.last_command is not None:
            # The robot re-sent the state it waits on: our command was lost; send it again.
            return self.pub.publish(Float64MultiArray(data=[float(v)
                                                            for v in self.last_command]))
        self.counts['joint states'] += 1
        self.latest = (time.monotonic(), obs, stamp)
        if self.tripped and self.active:
            self.tripped = False
            self.get_logger().info('joint states are back: commanding again')
        if self.lockstep and self.active:
            self.last_stamp = stamp
            self.command(self.latest)

    def on_tick(self):
        if self.check_watchdog() and self.latest is not None:
            self.command(self.latest)

    def check_watchdog(self):
        """True while joint states are fresh; else sends the safe command once."""
        fresh = self.latest is not None and \
            time.monotonic() - self.latest[0] <= self.watchdog_ms / 1000.0
        if not fresh and not self.tripped and self.latest is not None:
            self.tripped = True
            self.counts['watchdog trips'] += 1
            self.send_safe(f'no joint state for {self.watchdog_ms:g} ms')
        return fresh and not self.tripped

    def command(self, latest):
        received, obs, _ = latest
        action = self.session.run(None, {self.input_name: obs[None]})[0][0]
        values = command_of(self.sidecar, action, self.units)
        self.pub.publish(Float64MultiArray(data=[float(v) for v in values]))
        self.latency.append(time.monotonic() - received)
        self.last_command = values
        self.counts['commands'] += 1

    def send_safe(self, why):
        if self.pub is None:
            return
        n = len(self.sidecar['action'])
        values = self.last_command if self.safe == 'hold' and self.last_command is not None \
            else np.zeros(n)
        self.pub.publish(Float64MultiArray(data=[float(v) for v in values]))
        self.counts['safe commands'] += 1
        self.get_logger().warning(f'safe command ({self.safe}): {why}')

    def diagnostic_values(self):
        values = dict(self.counts)
        values['active'] = self.active and not self.tripped
        if self.latency:
            ms = np.array(self.latency) * 1000.0
            values['latency ms (median)'] = float(np.median(ms))
            values['latency ms (p99)'] = float(np.percentile(ms, 99))
        return values

    def close(self):
        """A stop signal: the safe command (run_node waits until the controller has it: a
        controller keeps applying the last effort it got)."""
        if self.active:
            self.send_safe('stopped')


def main(argv=None):
    """`python -m dexr_ros.deploy POLICY_DIR [--ros-args ...]`."""
    argv = sys.argv[1:] if argv is None else list(argv)
    import argparse
    ros = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    ours, ros_args = argv[:ros], argv[ros:]
    parser = argparse.ArgumentParser(
        prog='python -m dexr_ros.deploy',
        description='Run an exported policy (python -m dexr_ros.export) on ros2_control\'s '
        'standard topics: joint_states in, commands out, a lifecycle node (docs/deploy.md). '
        'Everything after --ros-args goes to ROS: parameters (-p name:=value), remaps, '
        '--params-file.')
    parser.add_argument('policy_dir', metavar='POLICY_DIR',
                        help='the folder python -m dexr_ros.export wrote')
    args = parser.parse_args(ours)           # --help exits 0; a bad line exits 2, as before
    return run_node(lambda: DeployNode(policy_dir=args.policy_dir), ['deploy', *ros_args])


if __name__ == '__main__':
    sys.exit(main())
