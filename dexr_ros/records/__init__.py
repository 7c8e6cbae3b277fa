"""What a run leaves behind, below every trainer and node: run directories, their CSVs,
checkpoints and replays (runio), the host a run ran on (host), and rosbag2 bags (bags)."""
