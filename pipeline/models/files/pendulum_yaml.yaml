# The planar pendulum of thesis 2.22–2.24 in Cartesian coordinates, declared in YAML:
# the same Lagrangian as pipeline/models/pendulum.py (docs/models-in-yaml.md).
#   T = ½ m (ẋ² + ẏ²),  U = m g y,  D = ½ c (ẋ² + ẏ²),  rod: x² + y² − l² = 0
name: pendulum_yaml
description: planar pendulum, Cartesian coordinates, holonomic rod constraint
equations: "2.22–2.24, 2.46–2.52, 3.18–3.20"

coordinates:
  x: {unit: m, meaning: bob abscissa}
  y: {unit: m, meaning: bob height (the pivot at the origin)}

parameters:
  m: {default: 1.0, unit: kg, meaning: bob mass, source: "assumed: thesis gives none", positive: true}
  g: {default: 9.81, unit: m/s^2, meaning: gravity, source: thesis 4.1 value, positive: true}
  l: {default: 1.0, unit: m, meaning: rod length, source: "assumed: thesis gives none", positive: true}
  c: {default: 0.0, unit: N·s/m, meaning: viscous damping, source: "assumed: 0 (thesis undamped)"}

masses:
  bob: {mass: m, position: "[x, y]"}

potential: m*g*y
dissipation: 0.5*c*(x_dot^2 + y_dot^2)

holonomic:
  rod: {expression: "x^2 + y^2 - l^2", unit: m², meaning: rod length (2.23)}

inputs:
  tau_x: {coordinate: x}
  tau_y: {coordinate: y}

# hanging at rest below the pivot (at the pivot the rod's gradient vanishes)
initial:
  x: 0
  y: -l

formulation: {method: lambda_dot, alpha: 5.0, beta: 5.0, gamma: 5.0, sigma: 5.0}

scene:
  plane: xz
  spheres:
    bob: {at: bob, radius: 0.05}
  segments:
    rod: {from: "[0, 0]", to: bob}
  path: bob
