"""What the runs say: grids of runs (grid), loading a run's record (runs), figures, the evidence
page (report) and the claims it decides (claims)."""
