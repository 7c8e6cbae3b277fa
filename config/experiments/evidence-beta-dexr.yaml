# Issue 25: evidence-beta.yaml's DEXR cells re-run with p following the run's env steps (it
# decayed per episode before, so on Hopper, whose episodes last 12-120 steps, p sat at its floor
# from ~9% of the budget on and int acted in ~6% of the steps). Same networks, budget, seeds and
# betas as the cells they replace; exp, derl and td3 are untouched (they have no schedule).
#   python -m dexr_ros.experiments run config/experiments/evidence-beta-dexr.yaml \
#     --out runs/rerun/evidence-beta
# The report then keeps these runs in evidence-beta's data folder, replacing the old cells.
seeds: [0, 1, 2, 3, 4]
budget: {locomotion: 30000}
eval_every: 5000
eval_episodes: 5
hidden: [64, 64]
intrinsic_hidden: [64, 64]
population: 20
cells:
  - tasks: [Hopper]
    algorithms: [dexr]
    intrinsic: [disagreement]
    beta: [1, 10, 100, 1000]
