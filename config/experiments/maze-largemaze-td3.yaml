# A.2.1's "td3 fails on Large-Maze" under TD3's own update (the paper's), beside the remedy's td3
# cell in maze-remedy-layouts-150k.yaml: td3 on PointMaze-LargeMaze at 150k, (64, 64), 5 seeds,
# one population (about 25 minutes of one core of a 2-core host).
#   python -m dexr_ros.experiments run config/experiments/maze-largemaze-td3.yaml \
#     --out runs/maze-largemaze-td3 --workers 1
seeds: [0, 1, 2, 3, 4]
budget: {PointMaze: 150000}
eval_every: 5000
eval_episodes: 5
hidden: [64, 64]
intrinsic_hidden: [64, 64]
population: 5
kept: docs/results/data/maze-largemaze-td3
cells:
  - tasks: [PointMaze-LargeMaze]
    algorithms: [td3]
