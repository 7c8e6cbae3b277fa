"""python -m dexr_ros.experiments: run, resume and inspect a grid of runs.

A command of the package; the code is in dexr_ros/grids/grid.py.
"""
import sys

from .grids.grid import main

if __name__ == '__main__':
    sys.exit(main())
