# Issue 46 item 3 at the paper's width (A.4.1: (256, 256) agents and intrinsic model):
# PointMaze-MediumUMaze, 150k, 5 seeds, with the remedy study's winner on every TD3 actor:
# dexr at beta 10000 and td3 first, then dexr at beta 1 (about 50 minutes a run on a 2-core
# host: docs/performance.md). One run a job (population: 1): at (256, 256) stacking five
# members buys this CPU nothing (6 members: 1.08x one run, docs/performance.md), and a job of
# about 50 minutes finishes, and is kept, inside a session. On a GPU host, run it as one
# population per algorithm (population: 10).
#   python -m dexr_ros.experiments run config/experiments/maze-remedy-256.yaml \
#     --out runs/maze-remedy-256 --workers 2
seeds: [0, 1, 2, 3, 4]
budget: {PointMaze: 150000}
eval_every: 5000
eval_episodes: 5
hidden: [256, 256]
intrinsic_hidden: [256, 256]
population: 1
kept: docs/results/data/maze-remedy-256
cells:
  - tasks: [PointMaze-MediumUMaze]
    algorithms: [td3, dexr]        # jobs in this order: td3, dexr beta 10000, dexr beta 1
    intrinsic: [disagreement]
    beta: [10000, 1]
    actor: [{q_term: normalised, preact_penalty: 0.01}]
