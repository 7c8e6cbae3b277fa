# Issue 31, goal 3: bf16-check's Hopper cell (dexr + Disagreement, beta 1, fp32 and bf16,
# 50k, (256, 256)) at five seeds: at three its mean over evaluations put bf16 11% below fp32
# with separate intervals, where the final returns overlapped. Seeds 0-2 are the kept runs
# (copy docs/results/data/bf16-check/Hopper into the root first: finished runs are skipped);
# 3 and 4 run as one population job of two per precision (~1 h on a 2-core host with AMX;
# without AMX or AVX-512 BF16 torch emulates bf16 matmuls, ~19x slower: ~9 h for bf16).
#   python -m dexr_ros.experiments run config/experiments/bf16-check-hopper-5seeds.yaml \
#     --out runs/bf16-check --no-figures
seeds: [0, 1, 2, 3, 4]
budget: {locomotion: 50000}
eval_every: 5000
eval_episodes: 5
population: 3
cells:
  - tasks: [Hopper]
    algorithms: [dexr]
    intrinsic: [disagreement]
    beta: [1]
    precision: [fp32, bf16]
