# Fig. 10 (DEXR is not sensitive to p) on the env-step schedule (issue 41 item 3): DEXR at
# beta 1 and 1000 on Hopper and HalfCheetah, 30k steps, 5 seeds, (64, 64) as evidence-beta, under
# five schedules of p: initial 0.1 / 0.01 / 0.001, each constant, and 0.1 and 0.01 falling to
# 0.001 over the learning phase (decay_steps = budget - warm-up: Hopper 1k of TD3's random start
# steps, HalfCheetah 10k); the fifth, 0.01 -> 0.001, is the paper's own (A.5), run here again
# because the kept evidence-beta cells predate Disagreement's s' target. Exp's cells in
# evidence-beta are the reference without a switch.
# 100 runs, 3M env steps: 4780 s (1 h 20 min) on a 2-core AMD EPYC host, 2 workers, 6 population
# jobs (2026-12-22; the host ran tests beside it); the results page has its section.
#   python -m dexr_ros.experiments run config/experiments/fig10-schedule.yaml --out runs/fig10-schedule
seeds: [0, 1, 2, 3, 4]
budget: {locomotion: 30000}
eval_every: 5000
eval_episodes: 5
hidden: [64, 64]
intrinsic_hidden: [64, 64]
population: 20
cells:
  - tasks: [Hopper]
    algorithms: [dexr]
    intrinsic: [disagreement]
    beta: [1, 1000]
    truncation: [[0.1, 0.1, 0], [0.01, 0.01, 0], [0.001, 0.001, 0], [0.1, 0.001, 29000],
                 [0.01, 0.001, 29000]]
  - tasks: [HalfCheetah]
    algorithms: [dexr]
    intrinsic: [disagreement]
    beta: [1, 1000]
    truncation: [[0.1, 0.1, 0], [0.01, 0.01, 0], [0.001, 0.001, 0], [0.1, 0.001, 20000],
                 [0.01, 0.001, 20000]]
