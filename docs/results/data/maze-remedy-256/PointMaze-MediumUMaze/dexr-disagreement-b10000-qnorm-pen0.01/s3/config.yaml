task: PointMaze-MediumUMaze
steps: 150000
seed: 3
start_steps: 1000
eval_every: 5000
eval_episodes: 5
log_every: 1000
threads: 1
agent:
  algorithm: dexr
  beta: 10000.0
  int_reward_scale: 1.0
  impl: fast
  td3:
    hidden:
    - 256
    - 256
    lr: 0.0003
    gamma: 0.99
    tau: 0.005
    policy_noise: 0.2
    noise_clip: 0.5
    policy_delay: 2
    batch_size: 256
    expl_noise: 0.1
  actor:
    preact_penalty: 0.01
    q_term: normalised
    bounds: tanh
    agents: all
    trunk: plain
  intrinsic:
    model: disagreement
    hidden:
    - 256
    - 256
    lr: 0.0001
    batch_fraction: 0.25
    ensemble_size: 5
    feature_dim: 64
    icm_forward_weight: 0.2
    target: next_obs
  eipo:
    hidden:
    - 64
    - 64
    lr: 0.0003
    num_envs: 32
    num_steps: 32
    minibatch: 64
    epochs: 10
    gamma: 0.99
    gae_lambda: 0.95
    clip: 0.2
    value_coef: 0.5
    entropy_coef: 0.0
    max_grad_norm: 0.5
    alpha: 0.5
    alpha_lr: 0.005
    alpha_grad_clip: 0.05
    switch_rule: raw
truncation:
  truncation_p: 0.01
  truncation_p_final: 0.01
  truncation_decay_start: 0
  truncation_decay_steps: 0
precision: fp32
device: cpu
population: 1
