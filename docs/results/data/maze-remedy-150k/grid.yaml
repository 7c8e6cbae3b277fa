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
kept: docs/results/data/maze-remedy-150k
cells:
- tasks:
  - PointMaze-MediumUMaze
  algorithms:
  - dexr
  intrinsic:
  - disagreement
  beta:
  - 10000
  - 1
  actor:
  - q_term: normalised
    preact_penalty: 0.01
  - {}
- tasks:
  - PointMaze-MediumUMaze
  algorithms:
  - td3
  - exp
  - derl
  intrinsic:
  - disagreement
  beta:
  - 10000
  - 1
  actor:
  - q_term: normalised
    preact_penalty: 0.01
