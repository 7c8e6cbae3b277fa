# Issue 46 item 2: which remedy makes the frozen explorer explore. The rule that picks the
# winner was written before these runs, in docs/maze-diagnosis.md ("The remedy study").
# PointMaze-MediumUMaze, 25k env steps, (64, 64) agents and intrinsic model, seeds 0 1 2,
# dexr + Disagreement at beta 10000: each remedy (core/actor_loss.py) at one to three strengths,
# on every actor and on int alone, beside TD3's own update (the paper's) at beta 1 and 10000.
#   python -m dexr_ros.experiments run config/experiments/remedy-study.yaml \
#     --out runs/remedy-study --workers 2
#   python -m dexr_ros.reporting.maze_diagnosis runs/remedy-study/*/*/s* --out DIR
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
    beta: [1, 10000]
  - tasks: [PointMaze-MediumUMaze]
    algorithms: [dexr]
    intrinsic: [disagreement]
    beta: [10000]
    actor:
      - {preact_penalty: 0.1}
      - {preact_penalty: 1.0}
      - {q_term: normalised}
      - {q_term: normalised, preact_penalty: 0.001}
      - {q_term: normalised, preact_penalty: 0.01}
      - {q_term: normalised, preact_penalty: 0.1}
      - {bounds: inverting}
      - {q_term: normalised, preact_penalty: 0.01, agents: int}
      - {bounds: inverting, agents: int}
