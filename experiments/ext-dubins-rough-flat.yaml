# Beyond the thesis (issue 19, docs/extensions.md): the rough-terrain vehicle
# (13 coordinates) on flat ground along the Fig. 5.12 Dubins problem (0, 0, 0) ->
# (30, 30, 0) in closed loop, LQR through tau_d and tau_alpha, against the thesis'
# open-loop schedule (fig-5.11-rough-dubins-flat: endpoint 0.913 m in the thesis,
# 0.115 m in dde's replay).
# The nominal is the model's own steady roll / steady turn at every instant
# (rough_terrain_vehicle.steady_turn: the lean and disk offset that hold the curvature),
# exact on the lines and arcs, not at the (blended) joins. Assumed (beyond the thesis):
#   - speed 1.3 m/s (about the thesis' flat run), turning radius 15 m: the steady turn
#     needs d = -0.844 m (left) / +0.844 m (right) of the 1.25 m half axle; the thesis'
#     12.5 m would need 1.013 m, too close to the end of the axle for the feedback
#   - curvature jumps blended over 2 m, 2 s straight before the path, the reference goes
#     on along the last arc after the goal (arrival at 38.25 s). With radius 15 m the
#     Dubins path is LSR with an empty straight (two quarter circles)
#   - frozen-time LQR (the thesis' 5.3.2 method), weights and exclusions as
#     ext-rough-bump-lqr (lambda_1..8, phi, alpha, alpha_dot out: docs/extensions.md);
#     feedforward of the nominal inputs (tau_d holds the disk off-centre on the arcs)
#   - start on the nominal: at speed, axle centre 2.6 m before the start pose
name: ext-dubins-rough-flat
description: Rough-terrain vehicle on flat ground, LQR along the Dubins path (0,0,0) -> (30,30,0) (beyond the thesis)
model:
  name: rough_terrain_vehicle
  params: {m_d: 4.0, m_1: 0.5, m_2: 0.5, r_ini: 0.75, r_d: 0.4, k: 250.0, mu: 12.0, g: 9.81,
           l: 2.5, traction_sign: 1.0}
formulation: {method: lambda_dot, alpha: 12.0, beta: 12.0, gamma: 12.0}
terrain: {type: flat}
initial:   # assumed: on the nominal (steady roll at 1.3 m/s: r = 0.657044 m)
  q: {x1: -2.6, y1: -1.25, x2: -2.6, y2: 1.25, theta: 0.0, r1: 0.657044, r2: 0.657044}
  qdot: {x1: 1.3, x2: 1.3, phi: 1.978558}
controller:
  type: lqr
  flavour: frozen
  reference: {type: dubins, start: [0.0, 0.0, 0.0], goal: [30.0, 30.0, 0.0], radius: 15.0,
              speed: 1.3, hold: 2.0, blend: 2.0}   # assumed (see above)
  Q: {y1: 100.0, y2: 100.0, theta: 100.0, x1: 10.0, x2: 10.0, d: 1000.0, default: 1.0}   # assumed
  R: {default: 0.01}                                                                  # assumed
  exclude: [lambda_1, lambda_2, lambda_3, lambda_4, lambda_5, lambda_6, lambda_7, lambda_8,
            phi, alpha, alpha_dot]
  # assumed: gains and nominal every 0.25 s, interpolated by cubic B-splines. Linear
  # tables put a kink into u(t) at every knot, which CVODES resolves with ~40 small steps
  # each (measured on this file: 19,606 steps, 28 s with linear tables every 0.1 s;
  # 3,018 steps, 1.5 s with these; endpoint error 0.02466 -> 0.02473 m)
  gain_dt: 0.25
  interpolation: bspline
horizon: {t_end: 41.0, dt: 0.05}   # assumed: 2.75 s past the arrival
solver: {method: cvodes_bdf, rtol: 1.0e-8, atol: 1.0e-10}
