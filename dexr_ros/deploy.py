"""python -m dexr_ros.deploy POLICY_DIR: an exported policy on ros2_control's standard topics.

A command of the package; the code is in dexr_ros/nodes/deploy.py.
"""
import sys

from .nodes.deploy import main

if __name__ == '__main__':
    sys.exit(main())
