# Issue 46 item 3: the maze to an answer with the remedy study's winner (the Q term over its
# mean |Q| plus a pre-tanh penalty of 0.01 on every TD3 actor; docs/maze-diagnosis.md), beside
# TD3's own update (the paper's) run with the same code. PointMaze-MediumUMaze, 150k env steps,
# (64, 64) networks, 5 seeds, A.4.3's beta in {1, 10000}, Disagreement. The paper's update for
# td3 at 150k is kept already (evidence-maze-150k/td3: td3 has no intrinsic model, so the s'
# target does not touch it); dexr's kept 150k cells predicted s' - s, so dexr under the
# paper's update runs again here. Cells in the order they run (most decisive first).
#   python -m dexr_ros.experiments run config/experiments/maze-remedy-150k.yaml \
#     --out runs/maze-remedy-150k --workers 2
# Each member checkpoints at every evaluation; each finished job's small files go to
# docs/results/data/maze-remedy-150k (kept:), which is what the same command resumes from on a
# machine that lost runs/ (commit them as they come).
seeds: [0, 1, 2, 3, 4]
budget: {PointMaze: 150000}
eval_every: 5000
eval_episodes: 5
hidden: [64, 64]
intrinsic_hidden: [64, 64]
population: 5
kept: docs/results/data/maze-remedy-150k
cells:
  - tasks: [PointMaze-MediumUMaze]
    algorithms: [dexr]
    intrinsic: [disagreement]
    beta: [10000, 1]
    actor: [{q_term: normalised, preact_penalty: 0.01}, {}]
  - tasks: [PointMaze-MediumUMaze]
    algorithms: [td3, exp, derl]
    intrinsic: [disagreement]
    beta: [10000, 1]
    actor: [{q_term: normalised, preact_penalty: 0.01}]
