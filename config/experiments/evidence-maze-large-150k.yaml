# Evidence step 3 at the issue's budget (docs/results.md): PointMaze-LargeUMaze at 150k env
# steps, td3, dexr, exp and derl with Disagreement at A.4.3's beta in {1, 10000}, 5 seeds,
# (64, 64) networks as in evidence-maze.yaml. The maze's truncation p is constant (A.5), so
# nothing depends on the budget and these runs continue the 50k ones exactly:
#   python -m dexr_ros.experiments run config/experiments/evidence-maze-large-150k.yaml \
#     --out runs/evidence-maze-large-150k --extend-from runs/evidence-maze
# (without --extend-from they train from step 0 and give the same runs).
seeds: [0, 1, 2, 3, 4]
budget: {PointMaze: 150000}
eval_every: 5000
eval_episodes: 5
hidden: [64, 64]
intrinsic_hidden: [64, 64]
population: 10
cells:
  - tasks: [PointMaze-LargeUMaze]
    algorithms: [td3, dexr, exp, derl]
    intrinsic: [disagreement]
    beta: [1, 10000]
