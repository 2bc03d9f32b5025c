# Constraint drift study: the rolling disk driven by small constant torques tau_phi = 0.05, tau_theta = 0.01 N m, formulation yun_sarkar.
extends: _disk-driven.yaml
name: drift-disk-driven-yun_sarkar
formulation: {method: yun_sarkar, gamma: 0.0}  # sigma unused: no holonomic constraint
