# Constraint drift study: the rolling disk coasting at phi_dot = 2 rad/s while turning at 0.4 rad/s, formulation yun_sarkar.
extends: _disk-free.yaml
name: drift-disk-free-yun_sarkar
formulation: {method: yun_sarkar, gamma: 0.0}  # sigma unused: no holonomic constraint
