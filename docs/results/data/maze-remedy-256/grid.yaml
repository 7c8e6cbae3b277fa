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
- 256
- 256
intrinsic_hidden:
- 256
- 256
population: 1
kept: docs/results/data/maze-remedy-256
cells:
- tasks:
  - PointMaze-MediumUMaze
  algorithms:
  - td3
  - dexr
  intrinsic:
  - disagreement
  beta:
  - 10000
  - 1
  actor:
  - q_term: normalised
    preact_penalty: 0.01
