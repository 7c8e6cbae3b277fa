"""python -m dexr_ros.report: rebuild the evidence page from grid roots or their kept data.

A command of the package; the code is in dexr_ros/reporting/report.py.
"""
import sys

from .reporting.report import main

if __name__ == '__main__':
    sys.exit(main())
