# Constraint drift study: the pendulum pushed by a small constant horizontal force tau_x = 0.05 N, formulation differentiated.
extends: _pendulum-driven.yaml
name: drift-pendulum-driven-differentiated
formulation: {method: differentiated}
