# Double pendulum in Cartesian coordinates with two holonomic rods: not a thesis model
# (the walk-through of docs/models-in-yaml.md). Every parameter value is assumed.
#
# q = (x1, y1, x2, y2): the two bobs in the vertical plane, the pivot at the origin,
# y up. Point masses on massless rods:
#   T = ½ m1 (ẋ1² + ẏ1²) + ½ m2 (ẋ2² + ẏ2²),   U = m1 g y1 + m2 g y2
#   rod1: x1² + y1² − l1² = 0,   rod2: (x2 − x1)² + (y2 − y1)² − l2² = 0   [m²]
# Two joint torques, declared by their virtual power (B(q) is derived, not a unit column):
# the shoulder torque on θ1 = atan2(x1, −y1), the elbow torque on θ2 − θ1 with
# θ2 = atan2(x2 − x1, −(y2 − y1)) (angles from the downward vertical).
# Small-angle normal modes (hanging): ω² = g [(m1+m2)(l1+l2) ∓ √((m1+m2)((m1+m2)(l1+l2)²
# − 4 m1 l1 l2))] / (2 m1 l1 l2).
name: double_pendulum
description: double pendulum in Cartesian coordinates, two holonomic rods, joint torques by virtual power
equations: "-"

coordinates:
  x1: {unit: m, meaning: first bob abscissa}
  y1: {unit: m, meaning: first bob height}
  x2: {unit: m, meaning: second bob abscissa}
  y2: {unit: m, meaning: second bob height}

parameters:
  m1: {default: 1.0, unit: kg, meaning: first bob mass, source: "assumed: example model", positive: true}
  m2: {default: 1.0, unit: kg, meaning: second bob mass, source: "assumed: example model", positive: true}
  l1: {default: 1.0, unit: m, meaning: first rod length, source: "assumed: example model", positive: true}
  l2: {default: 1.0, unit: m, meaning: second rod length, source: "assumed: example model", positive: true}
  g: {default: 9.81, unit: m/s^2, meaning: gravity, source: "assumed: standard gravity", positive: true}

definitions:
  theta1: atan2(x1, -y1)                  # first rod from the downward vertical
  theta2: atan2(x2 - x1, -(y2 - y1))      # second rod from the downward vertical

masses:
  bob1: {mass: m1, position: "[x1, y1]"}
  bob2: {mass: m2, position: "[x2, y2]"}

potential: m1*g*y1 + m2*g*y2

holonomic:
  rod1: {expression: "x1^2 + y1^2 - l1^2", unit: m², meaning: first rod length}
  rod2: {expression: "(x2 - x1)^2 + (y2 - y1)^2 - l2^2", unit: m², meaning: second rod length}

inputs:
  tau_shoulder: {power: tau_shoulder*ddt(theta1), unit: N·m, meaning: torque on the first rod at the pivot}
  tau_elbow: {power: tau_elbow*ddt(theta2 - theta1), unit: N·m, meaning: torque between the rods at the first bob}

initial:          # hanging at rest
  x1: 0
  y1: -l1
  x2: 0
  y2: -l1 - l2

formulation: {method: lambda_dot, alpha: 5.0, beta: 5.0}

scene:
  plane: xz
  segments:
    rod1: {from: "[0, 0]", to: bob1}
    rod2: {from: bob1, to: bob2}
  spheres:
    bob1: {at: bob1, radius: 0.05}
    bob2: {at: bob2, radius: 0.05}
  path: bob2

metrics:
  theta1_max: {expression: theta1, reduce: max_abs}
  theta2_max: {expression: theta2, reduce: max_abs}
