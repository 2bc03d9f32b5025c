"""Control for the thesis models (Sections 2.2.2, 3.2 and 5.3.2).

Controllability and the Kalman decomposition (3.37-3.42), LQR from the algebraic and
the differential Riccati equation (3.45-3.49), frozen-time and time-varying LQR.
"""
