# Evidence step 3's td3 baseline on PointMaze-MediumUMaze, split from evidence-maze.yaml so it ran
# beside the dexr/exp/derl populations instead of after them (same settings: 5 seeds, 50k env
# steps, (64, 64) networks, 1k start steps, 5 evaluation episodes every 5k).
seeds: [0, 1, 2, 3, 4]
budget: {PointMaze: 50000}
eval_every: 5000
eval_episodes: 5
hidden: [64, 64]
intrinsic_hidden: [64, 64]
population: 5
cells:
  - tasks: [PointMaze-MediumUMaze]
    algorithms: [td3]
