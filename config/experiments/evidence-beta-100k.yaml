# Evidence step 2 at step 1's budget (docs/results.md): robustness to beta on Hopper and
# SparseHopper (paper Fig. 5 and 8) at 100k env steps, as issue 12 asks; evidence-beta.yaml
# ran it at 30k. dexr, exp and derl with Disagreement at beta in {1, 10, 100, 1000}, 5 seeds
# each, one 20-member population job per algorithm and task, (64, 64) networks as in
# evidence-beta.yaml. A.5's truncation decays over the budget, so these runs cannot continue
# the 30k ones: they train from step 0. Per task ~2.5 h of one core for dexr, ~1.5 h for exp
# and for derl (~11 and ~16-20 env steps/s for 20 members, measured); the jobs checkpoint at
# every evaluation and an interrupted grid resumes where it stopped. td3 (5 seeds, ~17 min of a
# core per task) says what plain TD3 reaches with the same networks and budget:
#   python -m dexr_ros.experiments run config/experiments/evidence-beta-100k.yaml \
#     --workers 2 --out runs/evidence-beta-100k
seeds: [0, 1, 2, 3, 4]
budget: {locomotion: 100000}
eval_every: 5000
eval_episodes: 5
hidden: [64, 64]
intrinsic_hidden: [64, 64]
population: 20
cells:
  - tasks: [Hopper]
    algorithms: [dexr, exp, derl]
    intrinsic: [disagreement]
    beta: [1, 10, 100, 1000]
  - tasks: [SparseHopper]
    algorithms: [dexr, exp, derl]
    intrinsic: [disagreement]
    beta: [1, 10, 100, 1000]
  - tasks: [Hopper, SparseHopper]
    algorithms: [td3]
