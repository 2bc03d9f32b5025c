# Constraint drift study: the undamped pendulum released from 0.3 rad, formulation lambda_dot.
extends: _pendulum-free.yaml
name: drift-pendulum-free-lambda_dot
formulation: {method: lambda_dot, alpha: 5.0, beta: 5.0}  # gamma unused: no velocity constraint
