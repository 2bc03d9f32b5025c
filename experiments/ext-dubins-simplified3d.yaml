# Beyond the thesis (issue 19, docs/extensions.md): the simplified 3D model (5.44-5.57)
# under frozen-time LQR (the thesis' 5.3.2 method) along a whole Dubins path, the
# Fig. 5.12 problem (0, 0, 0) -> (30, 30, 0) that the thesis' conclusion says "is simply
# a combination" of its line and circle runs, but never runs.
# What is new here (all beyond the thesis, so all assumed):
#   - the reference is the Dubins path LSR for turning radius 6 m at 2 m/s, every
#     curvature jump blended over 1 m by a C2 quintic smoothstep centred on the join
#     (pipeline/control/reference.py): a dynamically feasible nominal needs a finite
#     lean rate; the blended path misses the goal by 4.6 mm (reference_goal_miss)
#   - the midpoint of the two contact points follows the path (point: contact_midpoint):
#     it moves like a unicycle with heading theta, so the nominal (z, beta, phi_dot,
#     inputs, multipliers) is exact through the transitions (DAE residual ~1e-14); the
#     centre of mass leans into the turns by z tan(beta) = 1.6 cm
#   - 2 s of straight driving (hold) before the path, and after the goal the reference
#     goes on along the last arc; the endpoint error is taken at the arrival (23.77 s)
#   - start on the nominal: at speed 2 m/s, 4 m before the start pose, at the steady
#     height of the line z = 0.31273 m, phi_dot = v/z = 6.3952 rad/s (rounded: the
#     controller removes the rest)
#   - weights, Baumgarte gamma and exclusions as fig-5.14 (assumed there too)
name: ext-dubins-simplified3d
description: Simplified 3D model, frozen-time LQR along the blended Dubins path (0,0,0) -> (30,30,0) (beyond the thesis)
model: {name: simplified_3d}
formulation: {method: lambda_dot, gamma: 5.0}   # gamma assumed (as fig-5.14)
initial:
  q: {x: -4.0, y: 0.0, z: 0.31273}               # assumed: on the nominal, 2 s before the path
  qdot: {x: 2.0, phi: 6.3952}                    # assumed: at speed
controller:
  type: lqr
  flavour: frozen
  reference: {type: dubins, start: [0.0, 0.0, 0.0], goal: [30.0, 30.0, 0.0], radius: 6.0,
              speed: 2.0, hold: 2.0, blend: 1.0, point: contact_midpoint}   # assumed (see above)
  Q: {x: 10.0, y: 100.0, z: 10.0, theta: 10.0, beta: 10.0, phi_dot: 1.0, default: 0.1}   # assumed (fig-5.14)
  R: {default: 1.0}                              # assumed (fig-5.14)
  exclude: [lambda_1, lambda_2, lambda_3, phi]
  gain_dt: 0.05                                  # assumed
  interpolation: bspline
horizon: {t_end: 26.0, dt: 0.01}                 # assumed: 2.2 s past the arrival
solver: {method: cvodes_bdf, rtol: 1.0e-8, atol: 1.0e-10, max_residual: 10.0}
