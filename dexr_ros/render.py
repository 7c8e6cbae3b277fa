"""python -m dexr_ros.render RUN_DIR: what a run learned, on video (headless MuJoCo, mp4).

A command of the package; the code is in dexr_ros/video/render.py.
"""
import sys

from .video.render import main

if __name__ == '__main__':
    sys.exit(main())
