"""Experiments: grids of runs (grid), their jobs on a Ray cluster (ray_grid, ray_timing), and the
stable-baselines3 TD3 peer that a grid's sb3_td3 cells train (peer_td3)."""
