# The differential drive in contact-point coordinates of thesis 3.50–3.53, declared in YAML:
# the same Lagrangian as pipeline/models/diff_drive.py, with its erratum (docs/errata.md:
# the lateral no-skid NC1 of 3.52 with the sign of the lateral direction (−sin θ, cos θ)).
# Not in the file: the nominal coordinates along a planar reference (the Python model's
# nominal_coordinates), so this model cannot run an lqr controller with a reference.
name: diff_drive_yaml
description: differential drive with contact-point coordinates, 3 nonholonomic + 2 holonomic constraints
equations: "3.50–3.55"

coordinates:
  x1: {unit: m}
  y1: {unit: m}
  x2: {unit: m}
  y2: {unit: m}
  theta: {unit: rad, meaning: heading}
  phi1: {unit: rad, meaning: right wheel angle}
  phi2: {unit: rad, meaning: left wheel angle}

parameters:
  m_c: {default: 1.0, unit: kg, meaning: mass at each contact point, source: thesis 3.51, positive: true}
  J_theta: {default: 0.6666666666666666, unit: kg·m^2, meaning: yaw inertia (½ J = 4/12),
            source: thesis 3.51, positive: true}
  J_w: {default: 0.5, unit: kg·m^2, meaning: wheel spin inertia (½ J = 1/4), source: thesis 3.51,
        positive: true}
  r: {default: 1.0, unit: m, meaning: wheel radius, source: thesis 3.2 (unit radius), positive: true}
  axle: {default: 1.0, unit: m, meaning: axle length, source: thesis 3.2 (unit axle), positive: true}

definitions:
  c: cos(theta)
  s: sin(theta)

masses:
  contact_1: {mass: m_c, position: "[x1, y1]"}
  contact_2: {mass: m_c, position: "[x2, y2]"}

kinetic: 0.5*J_theta*theta_dot^2 + 0.5*J_w*(phi1_dot^2 + phi2_dot^2)

nonholonomic:
  no_skid: {expression: -0.5*(x1_dot + x2_dot)*s + 0.5*(y1_dot + y2_dot)*c,
            meaning: "lateral no-skid of the centre (3.52, sign erratum)"}
  no_slip_1: {expression: x1_dot*c + y1_dot*s - r*phi1_dot, meaning: wheel 1 (3.52)}
  no_slip_2: {expression: x2_dot*c + y2_dot*s - r*phi2_dot, meaning: wheel 2 (3.52)}

holonomic:
  rigid_x: {expression: x1 - x2 - axle*s, meaning: axle rigidity (3.53)}
  rigid_y: {expression: y1 - y2 + axle*c, meaning: axle rigidity (3.53)}

inputs:
  tau_phi1: {coordinate: phi1}
  tau_phi2: {coordinate: phi2}

formulation: {method: lambda_dot, alpha: 5.0, beta: 5.0, gamma: 5.0}

scene:
  plane: xy
  disks:
    wheel_1: {center: "[x1, y1, r]", axis: "[-s, c, 0]", radius: r, angle: phi1}
    wheel_2: {center: "[x2, y2, r]", axis: "[-s, c, 0]", radius: r, angle: phi2}
  segments:
    axle: {from: "[x1, y1, r]", to: "[x2, y2, r]"}
  path: "[(x1 + x2)/2, (y1 + y2)/2]"
