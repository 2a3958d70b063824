"""Judging runs offline: the ideal closed loop, trajectories and their CSV, convergence
metrics and the paper-style plots. Nothing here runs on the packet path."""
