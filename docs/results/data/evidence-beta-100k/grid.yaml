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
population: 20
cells:
- tasks:
  - Hopper
  algorithms:
  - dexr
  - exp
  - derl
  intrinsic:
  - disagreement
  beta:
  - 1
  - 10
  - 100
  - 1000
- tasks:
  - SparseHopper
  algorithms:
  - dexr
  - exp
  - derl
  intrinsic:
  - disagreement
  beta:
  - 1
  - 10
  - 100
  - 1000
