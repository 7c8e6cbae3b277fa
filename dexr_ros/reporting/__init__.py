"""What the runs say: loading a run's record (runs), statistics (stats), figures, the claims the
evidence page decides (claims), the page itself (report), and the maze diagnosis."""
