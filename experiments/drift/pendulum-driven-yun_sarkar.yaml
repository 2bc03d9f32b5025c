# Constraint drift study: the pendulum pushed by a small constant horizontal force tau_x = 0.05 N, formulation yun_sarkar.
extends: _pendulum-driven.yaml
name: drift-pendulum-driven-yun_sarkar
formulation: {method: yun_sarkar, sigma: 5.0, gamma: 0.0}
