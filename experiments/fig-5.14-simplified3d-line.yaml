# Thesis Fig. 5.14: the simplified three-dimensional model (5.44-5.57) under LQR,
# following a straight line at constant rolling rate, no disturbance:
# (a) rolling rate phi_dot, (b) inclination beta, (c) x-y path.
# Thesis values (5.3.2): M = 2, m = 1, l = 1/2, g = 10, k = 350, c = 5 (= mu of 5.55),
# r_i = 1/3 (the model's defaults). Frozen-time gains: the thesis' method (an algebraic
# Riccati solution on the controllable subsystem at every grid time, 3.38-3.42).
# Assumed (the thesis gives none), marked "assumed" below:
#   - Baumgarte gamma = 5 1/s (gamma_1 of 5.52; alpha, beta unused: no holonomic constraint)
#   - speed 2 m/s along the x axis (nominal: z = 0.3127 m, phi_dot = 6.395 rad/s)
#   - start at rest at the static height z = 0.2762 m, 0.1 m off the line (y0 = 0.1)
#     so that the controller has to steer ("small error in the y value", 5.3.2)
#   - weights Q, R and gain_dt below; horizon 25 s, output step 0.01 s
#   - the design leaves out lambda_1..3 and phi (see docs/errata.md (Section 5.3)):
#     lambda are constraint impulses (feeding them back leaves steady offsets) and phi
#     is cyclic (with it, one rolling relation x-phi-z is uncontrollable)
name: fig-5.14-simplified3d-line
figure: "5.14"
description: Simplified 3D model, LQR (frozen-time, thesis 5.3.2) on a straight line (Fig. 5.14)
model: {name: simplified_3d}
formulation: {method: lambda_dot, gamma: 5.0}   # gamma assumed
initial:
  q: {y: 0.1}          # assumed initial lateral offset; z defaults to the static height
controller:
  type: lqr
  flavour: frozen
  reference: {type: line, start: [0.0, 0.0], heading: 0.0, speed: 2.0}   # speed assumed
  # assumed weights: lateral position first, then heading/lean/height/along-track
  Q: {x: 10.0, y: 100.0, z: 10.0, theta: 10.0, beta: 10.0, phi_dot: 1.0, default: 0.1}
  R: {default: 1.0}    # assumed
  exclude: [lambda_1, lambda_2, lambda_3, phi]
  gain_dt: 0.05        # assumed gain/nominal grid [s]
  interpolation: bspline   # smooth tables: ~10x fewer solver steps than linear (kinks every gain_dt)
horizon: {t_end: 25.0, dt: 0.01}   # assumed
# max_residual: a raw impulse on beta or z violates the velocity constraints by about
# 1.5 m/s until Baumgarte pulls them back (the run must not stop there)
solver: {method: cvodes_bdf, rtol: 1.0e-8, atol: 1.0e-10, max_residual: 10.0}
