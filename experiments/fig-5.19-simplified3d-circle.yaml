# Thesis Fig. 5.19: the simplified three-dimensional model (5.44-5.57) following a
# circle at constant rolling rate, no disturbance, frozen-time LQR (the thesis' method):
# (a) rolling rate phi_dot, (b) inclination beta, (c) x-y path.
# Thesis values (5.3.2): M = 2, m = 1, l = 1/2, g = 10, k = 350, c = 5 (= mu), r_i = 1/3.
# Assumed (the thesis gives none), marked "assumed" below:
#   - circle of radius 5 m about the origin, counter-clockwise from (0, -5) heading +x,
#     speed 2 m/s (nominal z = 0.3122 m, lean beta = atan(z/R) = 0.0624 rad,
#     phi_dot = 6.418 rad/s, tau_beta = 9.90 N m)
#   - start at rest on the circle at the static height (z = 0.2762 m), beta = 0
#   - Baumgarte gamma, weights, gain_dt and the design exclusions as in Fig. 5.14
#   - horizon 20 s (about 1.3 laps), output step 0.01 s
name: fig-5.19-simplified3d-circle
figure: "5.19"
description: Simplified 3D model, LQR (frozen-time, thesis 5.3.2) on a circle of radius 5 m (Fig. 5.19)
model: {name: simplified_3d}
formulation: {method: lambda_dot, gamma: 5.0}   # gamma assumed
initial:
  q: {x: 0.0, y: -5.0}     # assumed: on the circle, at rest; z defaults to the static height
controller:
  type: lqr
  flavour: frozen
  # radius, speed assumed; phase -pi/2 starts at (0, -R) heading +x
  reference: {type: circle, center: [0.0, 0.0], radius: 5.0, speed: 2.0, phase: -1.5707963267948966, direction: 1}
  Q: {x: 10.0, y: 100.0, z: 10.0, theta: 10.0, beta: 10.0, phi_dot: 1.0, default: 0.1}   # assumed
  R: {default: 1.0}        # assumed
  exclude: [lambda_1, lambda_2, lambda_3, phi]
  gain_dt: 0.05            # assumed
  interpolation: bspline   # smooth tables: ~40x fewer solver steps than linear (kinks every gain_dt)
horizon: {t_end: 20.0, dt: 0.01}   # assumed
# max_residual: a raw beta impulse violates the velocity constraints (~0.7 m/s) until
# Baumgarte pulls them back
solver: {method: cvodes_bdf, rtol: 1.0e-8, atol: 1.0e-10, max_residual: 10.0}
