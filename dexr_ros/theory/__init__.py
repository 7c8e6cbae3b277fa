"""The linear-MDP track (paper Appendix B): DEXR-LSVI-UCB against LSVI-UCB. No torch, no ROS."""
