# Evidence, EIPO at the longer budgets (issue 12): evidence-eipo.yaml's cells again at the
# budgets of evidence-beta-100k.yaml (Hopper, SparseHopper: 100k) and evidence-maze-150k.yaml /
# evidence-maze-large-150k.yaml (Medium-UMaze, Large-UMaze: 150k), so EIPO stands beside the TD3
# family at every budget. EIPO on PPO (A.1, A.4.2: (64, 64) networks, 32 envs x 32 steps per
# rollout) with Disagreement at beta = 1, 5 seeds, the same (64, 64) intrinsic model. EIPO runs
# keep no checkpoint (--extend-from cannot continue the shorter ones; an interrupted run starts
# over), so these start at step 0: ~900 env steps/s per run on one core, a few minutes a run.
seeds: [0, 1, 2, 3, 4]
budget: {locomotion: 100000, PointMaze: 150000}
eval_every: 5000
eval_episodes: 5
intrinsic_hidden: [64, 64]
cells:
  - tasks: [Hopper, PointMaze-MediumUMaze, SparseHopper, PointMaze-LargeUMaze]
    algorithms: [eipo]
    intrinsic: [disagreement]
    beta: [1]
