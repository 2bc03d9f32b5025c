"""Linear control along trajectories: controllability, Kalman decomposition and LQR.

Thesis Section 3.2 (equations 3.27-3.49) and Section 5.3.2.
"""
