# Constraint drift study: the undamped pendulum released from 0.3 rad, formulation gear.
extends: _pendulum-free.yaml
name: drift-pendulum-free-gear
formulation: {method: gear}
solver: {method: idas}
