# Thesis Figs. 3.3-3.5: LQR tracking of a circle-line-circle Dubins path by the
# differential drive of 3.50-3.53 (unit mass, radii and axle), simulated on the
# nonlinear model and (linear_prediction) on its linearization along the nominal.
# Assumed (the thesis gives none): start (0, 0, 0), goal (10, 10, 0), turning
# radius 3 m, speed 1 m/s, Baumgarte gains 5/5/5, weights below (positions much
# larger than the rest, some emphasis on heading and wheel rates, as 3.2 says),
# vehicle starting at rest at the start pose.
name: fig-3.3-diffdrive-lqr
figure: "3.3"
description: LQR (frozen-time, thesis 5.3.2 method) tracking a Dubins path, diff drive (Figs. 3.3-3.5)
model: {name: diff_drive}
formulation: {method: lambda_dot, alpha: 5.0, beta: 5.0, gamma: 5.0}
initial:
  q: {x1: 0.0, y1: -0.5, x2: 0.0, y2: 0.5, theta: 0.0}
controller:
  type: lqr
  flavour: frozen
  reference: {type: dubins, start: [0.0, 0.0, 0.0], goal: [10.0, 10.0, 0.0], radius: 3.0, speed: 1.0}
  Q: {x1: 100.0, y1: 100.0, x2: 100.0, y2: 100.0, theta: 10.0, phi1_dot: 1.0, phi2_dot: 1.0, default: 0.1}
  R: {default: 1.0}
  # multiplier integrators (uncontrollable) and the cyclic wheel angles are left out of the design
  exclude: [lambda_1, lambda_2, lambda_3, lambda_4, lambda_5, phi1, phi2]
  gain_dt: 0.05
  linear_prediction: true
horizon: {t_end: 20.0, dt: 0.02}
solver: {method: cvodes_bdf, rtol: 1.0e-8, atol: 1.0e-10}
