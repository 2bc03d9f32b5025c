# A model file shipped by a plugin package through the dde.models entry point group
# (pyproject.toml: spring_pendulum = "dde_cartpole"; docs/models-in-yaml.md).
# An elastic pendulum in polar coordinates: a bob on a spring from the pivot.
#   T = ½ m (ṙ² + r² θ̇²),  U = ½ k (r − l0)² − m g r cos θ,  D = ½ c ṙ²
name: spring_pendulum
description: elastic pendulum, polar coordinates (example plugin model file)
coordinates:
  r: {unit: m, meaning: spring length}
  theta: {unit: rad, meaning: angle from the downward vertical}
parameters:
  m: {default: 1.0, unit: kg, meaning: bob mass, source: "assumed: example plugin", positive: true}
  k: {default: 50.0, unit: N/m, meaning: spring stiffness, source: "assumed: example plugin", positive: true}
  l0: {default: 1.0, unit: m, meaning: spring rest length, source: "assumed: example plugin", positive: true}
  g: {default: 9.81, unit: m/s^2, meaning: gravity, source: "assumed: standard gravity", positive: true}
  c: {default: 0.0, unit: N·s/m, meaning: spring damping, source: "assumed: example plugin"}
masses:
  bob: {mass: m, position: "[r*sin(theta), -r*cos(theta)]"}
potential: 0.5*k*(r - l0)^2 - m*g*r*cos(theta)
dissipation: 0.5*c*r_dot^2
inputs:
  tau_r: {coordinate: r, meaning: force along the spring}
initial:
  r: l0 + m*g/k
formulation: {method: differentiated}
scene:
  segments:
    spring: {from: "[0, 0]", to: bob}
  spheres:
    bob: {at: bob, radius: 0.05}
  path: bob
