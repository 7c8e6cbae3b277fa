"""python -m dexr_ros.ctl: parameters and status of a running graph without ros2cli.

A command of the package; the code is in dexr_ros/client/ctl.py.
"""
import sys

from .client.ctl import main

if __name__ == '__main__':
    sys.exit(main())
