"""python -m dexr_ros.train: train in-process, without ROS: one run or a population.

A command of the package; the code is in dexr_ros/runners/train.py.
"""
import sys

from .runners.train import main

if __name__ == '__main__':
    sys.exit(main())
