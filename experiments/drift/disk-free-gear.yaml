# Constraint drift study: the rolling disk coasting at phi_dot = 2 rad/s while turning at 0.4 rad/s, formulation gear.
extends: _disk-free.yaml
name: drift-disk-free-gear
formulation: {method: gear}
solver: {method: idas}
