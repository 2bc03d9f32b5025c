# __NAME__: a model file for dde (written by `dde new model __NAME__`).
# The reference of every section is docs/models-in-yaml.md. As written, this template
# is a planar pendulum in Cartesian coordinates; edit it into your robot, then
#   dde check model models/__NAME__.yaml     energy balance, residuals, formulations
#   dde equations models/__NAME__.yaml       the equations dde derives (--latex too)
#   dde run SPEC                            a spec with  model: {file: models/__NAME__.yaml}
#
# Expressions are text: numbers, names, + - * / ^ (or **), parentheses, vectors [a, b],
# v[0] (the first component), and the functions sin cos tan asin acos atan atan2 sinh
# cosh tanh exp log sqrt abs min max if_else dot cross norm, ddt (the time derivative of
# an expression of the coordinates) and, on a terrain, terrain(x, y), terrain_dx,
# terrain_dy, terrain_gradient, terrain_normal. The velocity of a coordinate q is q_dot.

name: __NAME__
description: a planar pendulum in Cartesian coordinates (the dde template)
equations: "-"                 # the thesis equations it implements, or "-"

# the generalized coordinates q, in order; unit: m (default), rad, ...
coordinates:
  x: {unit: m, meaning: bob abscissa}
  y: {unit: m, meaning: "bob height (the pivot at the origin)"}

# every number of the model: a parameter (a spec sets it with model.params.NAME, a sweep
# sweeps it); source: a thesis reference, or "assumed: why"; positive: must be > 0
parameters:
  m: {default: 1.0, unit: kg, meaning: bob mass, source: "assumed: template", positive: true}
  g: {default: 9.81, unit: m/s^2, meaning: gravity, source: "assumed: standard gravity", positive: true}
  l: {default: 1.0, unit: m, meaning: rod length, source: "assumed: template", positive: true}
  c: {default: 0.0, unit: N·s/m, meaning: viscous damping, source: "assumed: template"}

# named expressions, usable in every later expression (in this order)
definitions:
  theta: atan2(x, -y)          # the rod's angle from the downward vertical

# named positions (for the scene, the metrics, later expressions); no mass
points:
  pivot: "[0, 0]"

# point masses: T gets ½ m v·v with v = ddt(position); the name is a point too
masses:
  bob: {mass: m, position: "[x, y]"}

# extra kinetic terms (a body's rotation: 0.5*J*theta_dot^2), the potential energy U and
# Rayleigh's dissipation function D; each an expression or a list of them (summed)
kinetic: []
potential: m*g*y
dissipation: 0.5*c*(x_dot^2 + y_dot^2)

# H(q) = 0 (unit of the residual: m by default) and N(q, q̇) = 0 (m/s by default)
holonomic:
  rod: {expression: "x^2 + y^2 - l^2", unit: m², meaning: the rod's length}
nonholonomic: {}

# inputs: a generalized force on one coordinate, or any input by its virtual power
# (P = input · rate, linear in the input and in the velocities: B(q) is derived)
inputs:
  tau_x: {coordinate: x, meaning: horizontal force on the bob}
  torque: {power: torque*ddt(theta), unit: N·m, meaning: torque on the rod at the pivot}

# default initial coordinates (expressions of the parameters); a spec's initial.q wins
initial:
  x: 0
  y: -l

# the default formulation and its gains (dde list formulations)
formulation: {method: lambda_dot, alpha: 5.0, beta: 5.0}

# what the recording draws: 2-vectors are in the plane (xz: drawn at (a, 0, b))
scene:
  plane: xz
  spheres:
    bob: {at: bob, radius: 0.05}
  segments:
    rod: {from: pivot, to: bob}
  path: bob

# summary columns: an expression along the run, reduced (final, initial, min, max,
# max_abs, mean, rms, integral, drift)
metrics:
  theta_max: {expression: theta, reduce: max_abs}
