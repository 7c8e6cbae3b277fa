# Default dexr_ros run: DEXR + Disagreement on PointMaze Medium-UMaze (paper Section 5.1, A.2).
# ROS params-file format, one section per node; `python -m dexr_ros.bringup` reads this, applies
# its command-line overrides, and hands each node its own section (--ros-args --params-file).
learner:
  ros__parameters:
    task: PointMaze-MediumUMaze
    algorithm: dexr              # dexr | td3 | exp | derl | eipo (on-policy, A.4.2)
    intrinsic: disagreement      # disagreement | icm | dynamics
    beta: 1.0                    # A.4.3: PointMaze beta in {1, 10000}
    # hidden: the TD3 family's [256, 256] (A.4.1) when not set; eipo's [64, 64] (A.4.2)
    batch_size: 256              # A.4.1 (the TD3 family)
    steps: 50000                 # the main job's budget (RunConfig's default: 100000)
    seed: 0
    # start_steps: TD3's own per task when not set (A.1): 1000 here, 10000 on HalfCheetah/Ant
    eval_every: 5000
    eval_episodes: 5
    log_every: 1000
    weights_every: 10
    # The actor remedy of issue 46 (docs/maze-diagnosis.md, "The remedy study"): every TD3
    # actor's Q term divided by its batch mean |Q|, plus a penalty on its pre-tanh outputs. It
    # passed the study's rule and, at 150k steps, solved Medium-UMaze at beta 10000 where TD3's
    # own update did not. TD3's own update (the paper's, and RunConfig's default) is
    # actor_q_term: plain, actor_preact_penalty: 0.0 (or --actor-q-term plain
    # --actor-preact-penalty 0 on the command line).
    actor_q_term: normalised
    actor_preact_penalty: 0.01
    # RunConfig's default is 0 (torch's own); the main job's learner takes both cores' worth:
    # it does the arithmetic, sim and policy are light
    threads: 2
policy:
  ros__parameters:
    # truncation_p, truncation_p_final, truncation_decay_start, truncation_decay_steps: the
    # task's A.5 schedule when not set (PointMaze: 0.01 constant; Hopper: 0.01 -> 0.001,
    # geometric over the run's env steps from the end of the warm-up to the end of the budget)
    expl_noise: 0.1              # TD3 collection noise
sim:
  ros__parameters:
    max_lag: 4                   # lockstep: env steps ahead of the learner, at most
    lockstep: true
