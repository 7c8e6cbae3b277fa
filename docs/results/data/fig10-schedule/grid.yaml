seeds:
- 0
- 1
- 2
- 3
- 4
budget:
  locomotion: 30000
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
  intrinsic:
  - disagreement
  beta:
  - 1
  - 1000
  truncation:
  - - 0.1
    - 0.1
    - 0
  - - 0.01
    - 0.01
    - 0
  - - 0.001
    - 0.001
    - 0
  - - 0.1
    - 0.001
    - 29000
  - - 0.01
    - 0.001
    - 29000
- tasks:
  - HalfCheetah
  algorithms:
  - dexr
  intrinsic:
  - disagreement
  beta:
  - 1
  - 1000
  truncation:
  - - 0.1
    - 0.1
    - 0
  - - 0.01
    - 0.01
    - 0
  - - 0.001
    - 0.001
    - 0
  - - 0.1
    - 0.001
    - 20000
  - - 0.01
    - 0.001
    - 20000
