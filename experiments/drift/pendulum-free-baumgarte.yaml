# Constraint drift study: the undamped pendulum released from 0.3 rad, formulation baumgarte.
extends: _pendulum-free.yaml
name: drift-pendulum-free-baumgarte
formulation: {method: baumgarte, alpha: 5.0, beta: 5.0}  # gamma unused: no velocity constraint
