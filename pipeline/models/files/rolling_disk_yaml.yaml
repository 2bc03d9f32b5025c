# The vertical disk rolling without slip of thesis 2.25–2.28, declared in YAML: the same
# Lagrangian as pipeline/models/rolling_disk.py, with its erratum (docs/errata.md: the
# printed 2.28 swaps sin and cos; the no-slip conditions of 2.6/2.26 are used).
#   T = ½ m (ẋ² + ẏ²) + ½ J_θ θ̇² + ½ J_φ φ̇²,  ẋ − r cos θ φ̇ = 0,  ẏ − r sin θ φ̇ = 0
name: rolling_disk_yaml
description: vertical disk rolling without slip on a plane (nonholonomic)
equations: "2.25–2.28, 2.53–2.57, 3.21–3.23"

coordinates:
  x: {unit: m, meaning: contact point abscissa}
  y: {unit: m, meaning: contact point ordinate}
  theta: {unit: rad, meaning: heading}
  phi: {unit: rad, meaning: rolling angle}

parameters:
  m: {default: 1.0, unit: kg, meaning: disk mass, source: "assumed: thesis gives none", positive: true}
  r: {default: 1.0, unit: m, meaning: disk radius, source: "assumed: thesis gives none", positive: true}
  J_theta: {default: 0.25, unit: kg·m^2, meaning: inertia about the vertical,
            source: "assumed: uniform thin disk, m r²/4", positive: true}
  J_phi: {default: 0.5, unit: kg·m^2, meaning: inertia about the axle,
          source: "assumed: uniform thin disk, m r²/2", positive: true}

masses:
  center: {mass: m, position: "[x, y]"}

kinetic: 0.5*J_theta*theta_dot^2 + 0.5*J_phi*phi_dot^2

nonholonomic:
  roll_x: {expression: x_dot - r*cos(theta)*phi_dot, unit: m/s, meaning: no slip along x (2.26)}
  roll_y: {expression: y_dot - r*sin(theta)*phi_dot, unit: m/s, meaning: no slip along y (2.26)}

inputs:
  tau_theta: {coordinate: theta}
  tau_phi: {coordinate: phi}

formulation: {method: lambda_dot, alpha: 5.0, beta: 5.0, gamma: 5.0, sigma: 5.0}

scene:
  plane: xy
  disks:
    disk: {center: "[x, y, r]", axis: "[-sin(theta), cos(theta), 0]", radius: r, angle: phi}
  path: "[x, y]"
