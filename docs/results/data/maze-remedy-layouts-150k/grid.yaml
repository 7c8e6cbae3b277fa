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
kept: docs/results/data/maze-remedy-layouts-150k
cells:
- tasks:
  - PointMaze-LargeUMaze
  - PointMaze-MediumMaze
  - PointMaze-LargeMaze
  algorithms:
  - dexr
  - td3
  - exp
  - derl
  intrinsic:
  - disagreement
  beta:
  - 10000
  actor:
  - q_term: normalised
    preact_penalty: 0.01
