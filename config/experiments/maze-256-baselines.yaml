# Issue 39, part 2: the maze at the paper's network size (A.4.1: (256, 256) actors, critics
# and intrinsic model), after the diagnosis and its fix (Disagreement predicts s', as the
# official code does). PointMaze-MediumUMaze, 150k env steps, A.4.3's beta in {1, 10000},
# 5 seeds. exp and derl, after dexr and td3 (maze-256.yaml):
#   python -m dexr_ros.experiments run config/experiments/maze-256-baselines.yaml \
#     --out runs/maze-256 --workers 2
# Interrupted, the same command resumes it (each member checkpoints at every evaluation).
seeds: [0, 1, 2, 3, 4]
budget: {PointMaze: 150000}
eval_every: 5000
eval_episodes: 5
hidden: [256, 256]
intrinsic_hidden: [256, 256]
population: 10
cells:
  - tasks: [PointMaze-MediumUMaze]
    algorithms: [exp, derl]
    intrinsic: [disagreement]
    beta: [1, 10000]
