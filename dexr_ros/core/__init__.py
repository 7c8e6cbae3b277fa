"""The algorithm core: agents, replay, intrinsic models, truncation, tasks, weights. No ROS."""
