# Issue 46 item 3, the paper's other layouts (Fig. 6: Large-UMaze, Medium-Maze, Large-Maze; the
# last two never ran here) at 150k, (64, 64), 5 seeds, with the remedy study's winner on every
# TD3 actor (the Q term over its mean |Q| plus a pre-tanh penalty of 0.01): dexr, exp and derl
# with Disagreement at beta 10000, and td3. After maze-remedy-150k.yaml; about 4 hours of a
# 2-core host per layout.
#   python -m dexr_ros.experiments run config/experiments/maze-remedy-layouts-150k.yaml \
#     --out runs/maze-remedy-layouts-150k --workers 2
seeds: [0, 1, 2, 3, 4]
budget: {PointMaze: 150000}
eval_every: 5000
eval_episodes: 5
hidden: [64, 64]
intrinsic_hidden: [64, 64]
population: 5
kept: docs/results/data/maze-remedy-layouts-150k
cells:
  - tasks: [PointMaze-LargeUMaze, PointMaze-MediumMaze, PointMaze-LargeMaze]
    algorithms: [dexr, td3, exp, derl]
    intrinsic: [disagreement]
    beta: [10000]
    actor: [{q_term: normalised, preact_penalty: 0.01}]
