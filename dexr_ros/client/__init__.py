"""A client of a running graph: its parameters and status without ros2cli
(python -m dexr_ros.ctl)."""
