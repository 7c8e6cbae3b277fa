# Issue 25: bf16-check.yaml's Hopper cell (dexr, fp32 and bf16) re-run with p following the
# run's env steps (it decayed per episode before and sat at its floor for most of the run).
# Same seeds, budget and (256, 256) networks; the PointMaze cell has a constant p: untouched.
#   python -m dexr_ros.experiments run config/experiments/bf16-check-hopper.yaml \
#     --out runs/rerun/bf16-check
seeds: [0, 1, 2]
budget: {locomotion: 50000}
eval_every: 5000
eval_episodes: 5
population: 3
cells:
  - tasks: [Hopper]
    algorithms: [dexr]
    intrinsic: [disagreement]
    beta: [1]
    precision: [fp32, bf16]
