"""Videos of a run's policy (render), the acting phase coloured in."""
