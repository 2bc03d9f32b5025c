# Constraint drift study: the rolling disk driven by small constant torques tau_phi = 0.05, tau_theta = 0.01 N m, formulation gear.
extends: _disk-driven.yaml
name: drift-disk-driven-gear
formulation: {method: gear}
solver: {method: idas}
