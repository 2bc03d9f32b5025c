# Constraint drift study: the rolling disk driven by small constant torques tau_phi = 0.05, tau_theta = 0.01 N m, formulation differentiated.
extends: _disk-driven.yaml
name: drift-disk-driven-differentiated
formulation: {method: differentiated}
