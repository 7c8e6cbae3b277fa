# Issue 46's fourth remedy, after the study (its rule and winner stay as they were: these cells
# are judged by the same rule against the study's own TD3 cell, and reported beside it, but the
# rule was run before them). LayerNorm in the actor's trunk (URLB's DDPG actor; ours without a
# gain and bias: core/config.py ActorLossConfig.trunk), on every actor, on int alone, and with
# the study's winner. PointMaze-MediumUMaze, 25k, (64, 64), seeds 0 1 2, dexr + Disagreement at
# beta 10000, as the study.
#   python -m dexr_ros.experiments run config/experiments/remedy-study-layernorm.yaml \
#     --out runs/remedy-study-layernorm --workers 1
#   python -m dexr_ros.reporting.maze_diagnosis runs/remedy-study-layernorm/*/*/s* --out DIR
seeds: [0, 1, 2]
budget: {PointMaze: 25000}
eval_every: 5000
eval_episodes: 5
hidden: [64, 64]
intrinsic_hidden: [64, 64]
population: 3
cells:
  - tasks: [PointMaze-MediumUMaze]
    algorithms: [dexr]
    intrinsic: [disagreement]
    beta: [10000]
    actor:
      - {trunk: layernorm}
      - {trunk: layernorm, agents: int}
      - {trunk: layernorm, q_term: normalised, preact_penalty: 0.01}
