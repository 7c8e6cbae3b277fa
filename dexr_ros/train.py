"""python -m dexr_ros.train: train in-process, without ROS: one run or a population.

A command of the package; the code is in dexr_ros/runners/train.py. The command gives it the
graph's tag check for `--replay-key-dir` (nodes/auth.py, a layer above the runners).
"""
import sys

from .runners.train import main as train_main


def bag_tag_check(key_dir):
    from .nodes.auth import bag_tag_check
    from .nodes.messages import RejectCounter
    return bag_tag_check(key_dir, RejectCounter(None).kind_of)


def main(argv=None):
    return train_main(argv, tag_check=bag_tag_check)


if __name__ == '__main__':
    sys.exit(main())
