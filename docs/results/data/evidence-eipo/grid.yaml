# Evidence, EIPO's cells (issue 14): EIPO on PPO (A.1, A.4.2: (64, 64) networks, 32 envs x 32
# steps per rollout, 10 epochs, minibatch 64, lr 3e-4) with Disagreement at beta = 1 (the paper's
# choice for EIPO: its intrinsic reward is normalised), 5 seeds, beside the TD3 family's cells of
# evidence-beta.yaml (Hopper, SparseHopper at 30k) and evidence-maze.yaml (Medium-UMaze and
# Large-UMaze at 50k), at the same budgets and the same (64, 64) intrinsic model. HalfCheetah
# (30k, beside evidence-beta-cheetah.yaml) was added later: finished runs are skipped.
seeds: [0, 1, 2, 3, 4]
budget: {locomotion: 30000, PointMaze: 50000}
eval_every: 5000
eval_episodes: 5
intrinsic_hidden: [64, 64]
cells:
  - tasks: [Hopper, PointMaze-MediumUMaze, SparseHopper, PointMaze-LargeUMaze]
    algorithms: [eipo]
    intrinsic: [disagreement]
    beta: [1]
  - tasks: [HalfCheetah]
    algorithms: [eipo]
    intrinsic: [disagreement]
    beta: [1]
