# Constraint drift study: the rolling disk coasting at phi_dot = 2 rad/s while turning at 0.4 rad/s, formulation lambda_dot.
extends: _disk-free.yaml
name: drift-disk-free-lambda_dot
formulation: {method: lambda_dot, gamma: 5.0}  # alpha, beta unused: no holonomic constraint
