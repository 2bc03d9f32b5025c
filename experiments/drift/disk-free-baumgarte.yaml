# Constraint drift study: the rolling disk coasting at phi_dot = 2 rad/s while turning at 0.4 rad/s, formulation baumgarte.
extends: _disk-free.yaml
name: drift-disk-free-baumgarte
formulation: {method: baumgarte, gamma: 5.0}  # alpha, beta unused: no holonomic constraint
