# Issue 25: Walker2d at 100k, the second early-terminating task, so no locomotion verdict rests
# on Hopper alone. dexr, exp and derl with Disagreement at beta 1 and 1000, td3 beside them,
# 5 seeds each; (64, 64) networks as evidence-beta-100k.yaml, TD3's 1k random start steps,
# A.5's p (0.01 -> 0.001) over the run's env steps. One 10-member population job per algorithm.
#   python -m dexr_ros.experiments run config/experiments/evidence-walker.yaml \
#     --out runs/evidence-walker
seeds: [0, 1, 2, 3, 4]
budget: {locomotion: 100000}
eval_every: 5000
eval_episodes: 5
hidden: [64, 64]
intrinsic_hidden: [64, 64]
population: 10
cells:
  - tasks: [Walker2d]
    algorithms: [dexr, exp, derl]
    intrinsic: [disagreement]
    beta: [1, 1000]
  - tasks: [Walker2d]
    algorithms: [td3]
