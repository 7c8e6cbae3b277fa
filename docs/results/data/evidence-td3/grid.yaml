# Evidence step 1 (docs/results.md): our td3 against stable-baselines3's TD3 with the same
# hyperparameters (A.4.1: (256, 256), lr 3e-4, batch 256, tau 0.005, policy noise 0.2 clipped
# at 0.5, delay 2, exploration noise 0.1) on Hopper-v5, 5 seeds, 100k env steps, TD3's own
# 1k random start steps. Our five seeds train as one population job; SB3's run one by one.
# About an hour with 2 workers on the 2-core machine.
seeds: [0, 1, 2, 3, 4]
budget: {locomotion: 100000}
eval_every: 5000
eval_episodes: 5
hidden: [256, 256]
population: 5
cells:
  - tasks: [Hopper]
    algorithms: [td3, sb3_td3]
