# Constraint drift study: the rolling disk coasting at phi_dot = 2 rad/s while turning at 0.4 rad/s, formulation differentiated.
extends: _disk-free.yaml
name: drift-disk-free-differentiated
formulation: {method: differentiated}
