"""What a run leaves behind, below every trainer and node: run directories, their CSVs and
replays (runio), the one checkpoint schema (checkpoints), the host a run ran on (host), and
rosbag2 bags (bags)."""
