# Evidence step 2 (docs/results.md): robustness to beta (paper Fig. 5 and 8). dexr, exp and
# derl with Disagreement at beta in {1, 10, 100, 1000}, 5 seeds each; a cell's 20 members
# (4 betas x 5 seeds) train as one population job. Deviations for this 2-core machine, stated
# in the results: (64, 64) actor/critic and intrinsic networks instead of A.4.1's (256, 256),
# and 30k env steps instead of step 1's 100k (a 20-member dexr population at (64, 64) runs at
# ~20 env steps/s, ~400 member steps/s, on one core). TD3's start steps (1k) and A.5's
# truncation schedule decaying over the budget, as everywhere. td3 beside them (5 seeds, added
# later: finished cells are skipped when the grid runs again) says what plain TD3 reaches on the
# same networks and budget.
seeds: [0, 1, 2, 3, 4]
budget: {locomotion: 30000}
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
