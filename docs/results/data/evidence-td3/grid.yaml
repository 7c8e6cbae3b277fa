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
- 256
- 256
population: 5
cells:
- tasks:
  - Hopper
  algorithms:
  - td3
  - sb3_td3
