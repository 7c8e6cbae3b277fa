# Issue 25: EIPO under the official code's stage-switch rule beside ours. The official code
# compares the objective means after normalising them (0 up to rounding, so the switch is near a
# coin flip); ours compares the raw means (docs/eipo.md). evidence-eipo-long.yaml ran ours on
# these cells; this runs the official rule on the same ones: Hopper at 100k and
# PointMaze-MediumUMaze at 150k, Disagreement at beta 1, 5 seeds, (64, 64) intrinsic model.
# ~1.5 min of one core a run.
#   python -m dexr_ros.experiments run config/experiments/evidence-eipo-switch.yaml \
#     --out runs/evidence-eipo-switch
seeds: [0, 1, 2, 3, 4]
budget: {locomotion: 100000, PointMaze: 150000}
eval_every: 5000
eval_episodes: 5
intrinsic_hidden: [64, 64]
cells:
  - tasks: [Hopper, PointMaze-MediumUMaze]
    algorithms: [eipo]
    intrinsic: [disagreement]
    beta: [1]
    eipo_switch: [normalised]
