# The grid behind docs/results.md, sized for this 2-core machine (about an hour with 2
# workers). Paper: Section 5.1, A.2-A.5. Deviations for the budget, all stated in the results:
# (64, 64) networks instead of A.4.1's (256, 256); 40k env steps on Medium-UMaze, 25k on the
# other layouts and 20k on locomotion instead of ~1M; one seed per cell. TD3's hyperparameters are otherwise the paper's; the
# truncation schedule is A.5's unless a cell lists others.
seeds: [0]
budget: {PointMaze-MediumUMaze: 40000, PointMaze: 25000, locomotion: 20000}
start_steps: 5000
eval_every: 5000
eval_episodes: 5
hidden: [64, 64]
cells:
  # The same cell through the ROS graph (sim, policy, learner processes).
  - tasks: [PointMaze-MediumUMaze]
    algorithms: [dexr]
    beta: [1]
    via_ros: true
  # Sparse navigation (Fig. 3): A.4.3's beta in {1, 10000}, Disagreement.
  - tasks: [PointMaze-MediumUMaze, PointMaze-LargeUMaze, PointMaze-MediumMaze, PointMaze-LargeMaze]
    algorithms: [td3, dexr, exp, derl]
    intrinsic: [disagreement]
    beta: [1, 10000]
  # Dense and sparse locomotion (Fig. 5): beta at both ends of A.4.3's range.
  - tasks: [Hopper, SparseHopper]
    algorithms: [td3, dexr, exp, derl]
    intrinsic: [disagreement]
    beta: [1, 1000]
  # A second seed where learning had started, for the beta-insensitivity comparison.
  - tasks: [Hopper]
    algorithms: [td3, dexr, exp, derl]
    intrinsic: [disagreement]
    beta: [1, 1000]
    seeds: [1]
  # Truncation schedule sensitivity (Fig. 10): two schedules besides A.5's.
  - tasks: [Hopper]
    algorithms: [dexr]
    beta: [1]
    truncation: [[0.05, 0.001, 15000], [0.01, 0.01, 0]]
