"""python -m dexr_ros.export: a run's exploitation actor as an ONNX model and its sidecar.

A command of the package; the code is in dexr_ros/deployment/export.py.
"""
import sys

from .deployment.export import main

if __name__ == '__main__':
    sys.exit(main())
