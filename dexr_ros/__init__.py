"""dexr_ros: DEXR and its baselines on MuJoCo tasks, as a graph of rclpy nodes."""

__version__ = '0.1.0'
