"""python -m dexr_ros.lsvi_compare: DEXR-LSVI-UCB against LSVI-UCB on a linear MDP.

A command of the package; the code is in dexr_ros/theory/compare.py.
"""
import sys

from .theory.compare import main

if __name__ == '__main__':
    sys.exit(main())
