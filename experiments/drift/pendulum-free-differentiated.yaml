# Constraint drift study: the undamped pendulum released from 0.3 rad, formulation differentiated.
extends: _pendulum-free.yaml
name: drift-pendulum-free-differentiated
formulation: {method: differentiated}
