"""Deployment speed: command rate and latency of the deploy node on the stand-in robot.

    python -m dexr_ros.benchmarks.deploy RUN_OR_POLICY_DIR [--rate 50] [--seconds 20]

The robot node runs in its own process in real time (JointState at the task's control period:
125 Hz for Hopper); the deploy node commands at --rate from the newest joint state. It prints
the achieved command rate and the latency from a joint state's arrival at the deploy node to
its command's publication (ONNX inference and the message), median and 99th percentile, and
the same for lockstep (one command per state: the round trip through the robot).
"""
import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from ..nodes.domains import process_domain
from ..records.host import cpu_description


def measure(policy_dir, rate, seconds, lockstep):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from std_msgs.msg import Float64MultiArray

    from ..nodes.deploy import DeployNode
    robot = subprocess.Popen([sys.executable, '-m', 'dexr_ros.standin.robot', '--ros-args',
                              '-p', 'task:=Hopper', '-p', f'lockstep:={str(lockstep).lower()}'],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    try:
        deploy = DeployNode(parameter_overrides=[
            Parameter('policy_dir', value=str(policy_dir)), Parameter('rate_hz', value=rate),
            Parameter('lockstep', value=lockstep), Parameter('watchdog_ms', value=1000.0)])
        probe = rclpy.create_node('probe')
        stamps = []
        probe.create_subscription(Float64MultiArray, 'commands',
                                  lambda m: stamps.append(time.monotonic()), 100)
        ex = SingleThreadedExecutor()
        for node in (deploy, probe):
            ex.add_node(node)
        deploy.trigger_configure()
        deadline = time.monotonic() + 30
        while getattr(deploy, 'latest_names', None) is None and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        deploy.trigger_activate()
        start = time.monotonic()
        while time.monotonic() - start < seconds:
            ex.spin_once(timeout_sec=0.01)
        rates = [s for s in stamps if s > start + 1.0]      # after a second of settling
        lat = np.array(deploy.latency) * 1000.0
        return (len(rates) - 1) / (rates[-1] - rates[0]) if len(rates) > 1 else 0.0, lat
    finally:
        robot.terminate()
        robot.wait(timeout=10)
        rclpy.try_shutdown()


def main(argv=None):
    p = argparse.ArgumentParser(prog='python -m dexr_ros.benchmarks.deploy',
                                description=__doc__.split('\n\n')[0])
    p.add_argument('policy', help='a policy directory (python -m dexr_ros.export) or a run '
                   'directory with one under policy/')
    p.add_argument('--rate', type=float, default=50.0, help='commands per second (timer mode)')
    p.add_argument('--seconds', type=float, default=20.0)
    args = p.parse_args(argv)
    print(f'host: {cpu_description()}', flush=True)   # numbers compare within one host
    os.environ.setdefault('ROS_DOMAIN_ID', str(process_domain()))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    policy = Path(args.policy)
    policy = policy / 'policy' if (policy / 'policy' / 'policy.yaml').is_file() else policy
    for lockstep in (False, True):
        rate, lat = measure(policy, args.rate, args.seconds, lockstep)
        mode = 'lockstep (one command per state)' if lockstep else f'timer at {args.rate:g} Hz'
        print(f'{mode:<36} {rate:8.1f} commands/s   latency state -> command: median '
              f'{np.median(lat):.3f} ms, p99 {np.percentile(lat, 99):.3f} ms '
              f'({lat.size} commands)', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
