# Evidence step 5 (docs/results.md): one cell of the sparse-maze grid (evidence-maze.yaml: dexr,
# Disagreement, beta 1, PointMaze-MediumUMaze, 50k env steps, (64, 64) networks) trained again
# through the ROS graph (bringup: sim, policy and learner processes, one actor), 3 seeds; its
# in-process twin is the same cell of evidence-maze (the report pairs them by task, algorithm,
# beta, seed and budget).
seeds: [0, 1, 2]
budget: {PointMaze: 50000}
eval_every: 5000
eval_episodes: 5
hidden: [64, 64]
intrinsic_hidden: [64, 64]
cells:
  - tasks: [PointMaze-MediumUMaze]
    algorithms: [dexr]
    intrinsic: [disagreement]
    beta: [1]
    via_ros: true
