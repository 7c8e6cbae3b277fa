"""The algorithm core: agents, replay, intrinsic models, truncation, tasks, serialisation. No ROS."""
