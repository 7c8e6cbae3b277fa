"""Keys and signatures of a run's messages (no ROS node here: the nodes use them through
nodes/signing.py, the runner and the bags through bag_tag_check)."""
