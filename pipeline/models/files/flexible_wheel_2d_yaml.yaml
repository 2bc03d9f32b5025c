# The two-dimensional flexible wheel on terrain f(x) of thesis 4.1–4.16, declared in YAML:
# the same Lagrangian as pipeline/models/flexible_wheel_2d.py, with its errata
# (docs/errata.md: damping μ = +10 with +∂D/∂q̇; 4.6 as printed by default,
# material_no_slip = 1 blends in the ε̇ term of the material no-slip condition).
#   contact (x, f(x)), ε = arctan f'(x), centre P_c = (x, f) + r (−sin ε, cos ε),
#   six rim points of mass m/6 at P_c + r (cos(θ + iπ/3), −sin(θ + iπ/3)),
#   U = ½ k (r − r0)² + m g y_c,  D = ½ μ ṙ²,  N = ẋ − r cos ε (θ̇ + s ε̇)
name: flexible_wheel_2d_yaml
description: 2D six-point flexible wheel with spring-damper radius on terrain f(x)
equations: "4.1–4.18"

coordinates:
  x: {unit: m, meaning: contact point abscissa}
  theta: {unit: rad, meaning: rolling angle}
  r: {unit: m, meaning: wheel radius}

parameters:
  m: {default: 1.0, unit: kg, meaning: wheel mass, source: thesis 4.1, positive: true}
  r0: {default: 1.0, unit: m, meaning: natural radius l0, source: thesis 4.1, positive: true}
  k: {default: 100.0, unit: N/m, meaning: total radial stiffness k_tot, source: thesis 4.1, positive: true}
  g: {default: 9.81, unit: m/s^2, meaning: gravity, source: thesis 4.1, positive: true}
  mu: {default: 10.0, unit: N·s/m, meaning: radial damping, source: "thesis 4.1 (sign erratum: +10)"}
  material_no_slip: {default: 0.0, unit: "-", meaning: "0: constraint 4.6 as printed, 1: material no-slip",
                     source: "option (docs/errata.md, Section 4.1)"}

definitions:
  f: terrain(x, 0)
  eps: atan(terrain_dx(x, 0))
  a1: theta + pi/3         # the angles of the rim points 1..5 (rim point 0 is at theta)
  a2: theta + 2*pi/3
  a3: theta + 3*pi/3
  a4: theta + 4*pi/3
  a5: theta + 5*pi/3

points:
  contact: "[x, f]"
  center: contact + r*[-sin(eps), cos(eps)]

masses:
  rim_0: {mass: m/6, position: "center + r*[cos(theta), -sin(theta)]"}
  rim_1: {mass: m/6, position: "center + r*[cos(a1), -sin(a1)]"}
  rim_2: {mass: m/6, position: "center + r*[cos(a2), -sin(a2)]"}
  rim_3: {mass: m/6, position: "center + r*[cos(a3), -sin(a3)]"}
  rim_4: {mass: m/6, position: "center + r*[cos(a4), -sin(a4)]"}
  rim_5: {mass: m/6, position: "center + r*[cos(a5), -sin(a5)]"}

potential: 0.5*k*(r - r0)^2 + m*g*center[1]
dissipation: 0.5*mu*r_dot^2

nonholonomic:
  no_slip:
    expression: x_dot - r*cos(eps)*(theta_dot + material_no_slip*ddt(eps))
    meaning: no slip along the ground (4.6)

inputs:
  tau_theta: {coordinate: theta}

# the static radius of 4.12 on flat ground (thesis 4.2)
initial:
  r: r0 - m*g/k

formulation: {method: lambda_dot, alpha: 1.0, beta: 1.0, gamma: 1.0}

scene:
  plane: xz
  disks:
    wheel: {center: center, axis: "[0, 1, 0]", radius: r, angle: theta + pi/2, rim_points: 6}
  arrows:
    contacts: {from: contact, vector: "0.5*r*[-sin(eps), cos(eps)]"}
  path: contact
  terrain: true

metrics:
  r_min: {expression: r, reduce: min}
  r_max: {expression: r, reduce: max}
  r_final: {expression: r, reduce: final}
  r_static: {expression: r0 - m*g/k, reduce: final}
