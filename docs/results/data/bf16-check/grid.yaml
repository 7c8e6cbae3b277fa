# Issue 11: does bf16 learn as well as fp32, before it may become the default precision?
# dexr + Disagreement at beta 1 on Hopper and PointMaze-MediumUMaze, 3 seeds, 50k env steps,
# the default (256, 256) actor/critic and intrinsic networks, each cell once in fp32 and once
# in bf16 (matmuls on bf16 copies of fp32 masters; masters, Adam state, losses and targets stay
# fp32). One population job per task and precision (3 members). The report's "bf16 beside
# fp32" section answers it (python -m dexr_ros.report ... runs/bf16-check). Cost on this 2-core
# machine (measured: a 3-member population at (256, 256) ran ~3 env steps/s in fp32 and ~7 in
# bf16 with 3 jobs sharing the 2 cores): about 3 h (fp32) and 1.5 h (bf16) of one core per
# task, ~9 h in all (the grid runs on the CPU; a larger machine runs its 4 jobs at once).
seeds: [0, 1, 2]
budget: {locomotion: 50000, PointMaze: 50000}
eval_every: 5000
eval_episodes: 5
population: 3
cells:
  - tasks: [Hopper, PointMaze-MediumUMaze]
    algorithms: [dexr]
    intrinsic: [disagreement]
    beta: [1]
    precision: [fp32, bf16]
