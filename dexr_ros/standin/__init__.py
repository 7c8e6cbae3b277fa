"""Stand-ins for the world beyond the graph: a MuJoCo robot speaking ros2_control's standard
topics, for training (bringup --world robot) and deploying without a robot at hand."""
