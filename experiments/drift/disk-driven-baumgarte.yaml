# Constraint drift study: the rolling disk driven by small constant torques tau_phi = 0.05, tau_theta = 0.01 N m, formulation baumgarte.
extends: _disk-driven.yaml
name: drift-disk-driven-baumgarte
formulation: {method: baumgarte, gamma: 5.0}  # alpha, beta unused: no holonomic constraint
