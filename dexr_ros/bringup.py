"""python -m dexr_ros.bringup: start and supervise the ROS graph (learner, sim and policy nodes).

A command of the package; the code is in dexr_ros/supervisor/bringup.py.
"""
import sys

from .supervisor.bringup import main

if __name__ == '__main__':
    sys.exit(main())
