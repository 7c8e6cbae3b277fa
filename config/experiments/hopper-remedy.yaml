# Issue 46 item 2, the remedy's cost on a dense task: the remedy study's winner (docs/
# maze-diagnosis.md, "The remedy study") on Hopper at 30k env steps, (64, 64), 5 seeds: dexr +
# Disagreement at beta 1 and 1000 and td3, every actor with the remedy. TD3's own update on the
# same cells is kept already: fig10-schedule (dexr, A.5's schedule) and evidence-beta (td3),
# the same code for that update (the remedies are off by default, bit for bit).
#   python -m dexr_ros.experiments run config/experiments/hopper-remedy.yaml \
#     --out runs/hopper-remedy --workers 2
# Finished jobs' small files go to docs/results/data/hopper-remedy (kept:), which is also
# what an interrupted campaign resumes from on a fresh machine.
seeds: [0, 1, 2, 3, 4]
budget: {locomotion: 30000}
eval_every: 5000
eval_episodes: 5
hidden: [64, 64]
intrinsic_hidden: [64, 64]
population: 5
kept: docs/results/data/hopper-remedy
cells:
  - tasks: [Hopper]
    algorithms: [dexr, td3]
    intrinsic: [disagreement]
    beta: [1, 1000]
    actor: [{q_term: normalised, preact_penalty: 0.01}]
