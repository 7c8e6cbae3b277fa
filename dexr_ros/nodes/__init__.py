"""Thin rclpy shells around the core: sim, policy and learner nodes and their message border."""
