# Constraint drift study: the pendulum pushed by a small constant horizontal force tau_x = 0.05 N, formulation baumgarte.
extends: _pendulum-driven.yaml
name: drift-pendulum-driven-baumgarte
formulation: {method: baumgarte, alpha: 5.0, beta: 5.0}  # gamma unused: no velocity constraint
