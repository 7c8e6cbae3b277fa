seeds:
- 0
- 1
- 2
- 3
- 4
budget:
  PointMaze: 150000
eval_every: 5000
eval_episodes: 5
hidden:
- 64
- 64
intrinsic_hidden:
- 64
- 64
population: 5
kept: docs/results/data/maze-largemaze-td3
cells:
- tasks:
  - PointMaze-LargeMaze
  algorithms:
  - td3
