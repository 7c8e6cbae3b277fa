seeds:
- 0
- 1
- 2
- 3
- 4
budget:
  locomotion: 100000
eval_every: 5000
eval_episodes: 5
hidden:
- 64
- 64
intrinsic_hidden:
- 64
- 64
population: 10
cells:
- tasks:
  - Walker2d
  algorithms:
  - dexr
  - exp
  - derl
  intrinsic:
  - disagreement
  beta:
  - 1
  - 1000
- tasks:
  - Walker2d
  algorithms:
  - td3
