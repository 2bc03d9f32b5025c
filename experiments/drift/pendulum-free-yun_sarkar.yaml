# Constraint drift study: the undamped pendulum released from 0.3 rad, formulation yun_sarkar.
extends: _pendulum-free.yaml
name: drift-pendulum-free-yun_sarkar
formulation: {method: yun_sarkar, sigma: 5.0, gamma: 0.0}
