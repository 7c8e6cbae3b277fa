"""The ROS graph: thin rclpy shells around the core (sim, policy, learner nodes and their message
border), the bringup that starts and supervises them, and ctl, a ros2cli stand-in."""
