# Evidence step 2's optional third task (issue 12: "add HalfCheetah if the budget allows"):
# robustness to beta (paper Fig. 5 and 8) on dense HalfCheetah. dexr, exp and derl with
# Disagreement at beta in {1, 10, 100, 1000}, 5 seeds each, one 20-member population job per
# algorithm, as evidence-beta.yaml. Deviations for this 2-core machine, stated in the results:
# (64, 64) networks and 30k env steps, of which TD3's first 10k on HalfCheetah are uniformly
# random (config.PAPER_START_STEPS), so each run learns for 20k steps (20 episodes). td3
# beside them says what plain TD3 reaches on the same budget and networks.
seeds: [0, 1, 2, 3, 4]
budget: {locomotion: 30000}
eval_every: 5000
eval_episodes: 5
hidden: [64, 64]
intrinsic_hidden: [64, 64]
population: 20
cells:
  - tasks: [HalfCheetah]
    algorithms: [dexr, exp, derl]
    intrinsic: [disagreement]
    beta: [1, 10, 100, 1000]
  - tasks: [HalfCheetah]
    algorithms: [td3]
