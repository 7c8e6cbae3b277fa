"""Start and supervise the dexr_ros node processes (a Python script, not ROS launch)."""
import argparse
import sys


def build_parser():
    parser = argparse.ArgumentParser(
        prog='python -m dexr_ros.bringup',
        description='Train DEXR (or a baseline) as a graph of rclpy nodes: sim, policy, learner.')
    parser.add_argument('--config', help='ROS params-file YAML (default: config/default.yaml)')
    parser.add_argument('--task', help='task id, e.g. PointMaze-MediumUMaze or Hopper')
    parser.add_argument('--algorithm', choices=['dexr', 'td3', 'exp', 'derl'])
    parser.add_argument('--intrinsic', choices=['disagreement', 'icm', 'dynamics'])
    parser.add_argument('--beta', type=float, help='intrinsic reward scale (Eq. 7)')
    parser.add_argument('--steps', type=int, help='env step budget')
    parser.add_argument('--seed', type=int)
    parser.add_argument('--actors', type=int, default=1, help='number of sim+policy pairs')
    parser.add_argument('--out', help='run directory')
    return parser


def main(argv=None):
    build_parser().parse_args(argv)
    print('the node graph is not built yet; see `python -m dexr_ros.bringup --help`',
          file=sys.stderr)
    return 2


if __name__ == '__main__':
    sys.exit(main())
