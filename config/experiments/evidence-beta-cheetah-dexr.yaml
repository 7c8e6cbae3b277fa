# Issue 25: evidence-beta-cheetah.yaml's DEXR cells re-run with p following the run's env
# steps. HalfCheetah's episodes all last 1000 steps, so the old per-episode decay already ran
# over the budget (p 0.01 -> 0.0011, int acted in ~72% of the steps), but from step 0, through
# the 10k random warm-up; now it starts at the warm-up's end. Same networks, budget, seeds and
# betas as the cells they replace; exp, derl and td3 are untouched (they have no schedule).
#   python -m dexr_ros.experiments run config/experiments/evidence-beta-cheetah-dexr.yaml \
#     --out runs/rerun/evidence-beta-cheetah
# The report then keeps these runs in evidence-beta-cheetah's data folder, replacing the old cells.
seeds: [0, 1, 2, 3, 4]
budget: {locomotion: 30000}
eval_every: 5000
eval_episodes: 5
hidden: [64, 64]
intrinsic_hidden: [64, 64]
population: 20
cells:
  - tasks: [HalfCheetah]
    algorithms: [dexr]
    intrinsic: [disagreement]
    beta: [1, 10, 100, 1000]
