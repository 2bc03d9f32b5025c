# Constraint drift study: the rolling disk driven by small constant torques tau_phi = 0.05, tau_theta = 0.01 N m, formulation lambda_dot.
extends: _disk-driven.yaml
name: drift-disk-driven-lambda_dot
formulation: {method: lambda_dot, gamma: 5.0}  # alpha, beta unused: no holonomic constraint
