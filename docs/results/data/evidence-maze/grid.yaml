# Evidence step 3 (docs/results.md): sparse navigation (paper Fig. 3, 4a). td3, dexr, exp and
# derl with Disagreement at A.4.3's beta in {1, 10000}, 5 seeds; one population job per
# algorithm (10 members: 2 betas x 5 seeds; td3's 5). Deviations for this 2-core machine,
# stated in the results: (64, 64) actor/critic and intrinsic networks instead of (256, 256),
# and 50k env steps instead of the issue's >= 150k (Medium-UMaze first; Large-UMaze resumes
# in a later session if this one ends first).
seeds: [0, 1, 2, 3, 4]
budget: {PointMaze: 50000}
eval_every: 5000
eval_episodes: 5
hidden: [64, 64]
intrinsic_hidden: [64, 64]
population: 10
# td3's Medium-UMaze cell runs from evidence-maze-td3.yaml (beside these populations).
cells:
  - tasks: [PointMaze-MediumUMaze]
    algorithms: [dexr, exp, derl]
    intrinsic: [disagreement]
    beta: [1, 10000]
  - tasks: [PointMaze-LargeUMaze]
    algorithms: [td3, dexr, exp, derl]
    intrinsic: [disagreement]
    beta: [1, 10000]
