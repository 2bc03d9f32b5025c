# Beyond the thesis (issue 19, docs/extensions.md): the Fig. 5.13 bump under wheel 1
# in closed loop. The thesis (and fig-5.13-rough-bump-corrected) cancels the heading
# change with an open-loop disk schedule computed in advance; here an LQR through the
# two inputs tau_d, tau_alpha holds the vehicle on its straight line, with no
# knowledge of the bump: the nominal is steady rolling on flat ground at 2.6 m/s
# (radii 0.6720 m inflated by the rolling, beta = delta = d = 0, disk at rest relative
# to the body; from the model itself: rough_terrain_vehicle.steady_roll), and the
# relief is a disturbance.
# Design (all assumed, beyond the thesis):
#   - one gain (flavour constant) from the linearization of the 34-state lambda_dot
#     system at t = 0 (flat ground; the line is time-invariant there). On the bump the
#     flat-ground nominal is not consistent (delta-bar = 0), so no feedforward: on a
#     straight line the nominal inputs are 0 anyway (steady_roll: tau = 0)
#   - left out of the design: lambda_1..8 (constraint impulses), phi, alpha (cyclic) and
#     alpha_dot: with the lambdas out, the angular momentum about the contact line (wheels
#     + disk) is a conserved integrator that the internal disk torque cannot change;
#     alpha_dot is the state it pins down (docs/extensions.md: the controllability study)
#   - weights: lateral position and heading first, disk offset, then the rest
#   - start on the nominal, at speed, 15 m before the bump centre (the thesis' run starts
#     at rest and spins up: same path, same speed at the bump)
# Model, terrain, Baumgarte gains and solver as fig-5.13-rough-bump-uncorrected.
name: ext-rough-bump-lqr
description: Rough-terrain vehicle over the Fig. 5.13 bump under LQR through tau_d, tau_alpha (beyond the thesis)
model:
  name: rough_terrain_vehicle
  params: {m_d: 4.0, m_1: 0.5, m_2: 0.5, r_ini: 0.75, r_d: 0.4, k: 250.0, mu: 12.0, g: 9.81,
           l: 2.5, traction_sign: 1.0}
formulation: {method: lambda_dot, alpha: 12.0, beta: 12.0, gamma: 12.0}
terrain: {type: gaussian, center: [15.0, 0.0], amplitude: 0.8, sigma: [1.0, 0.8]}   # as fig-5.13
initial:
  q: {x1: 0.0, y1: 0.0, x2: 0.0, y2: 2.5, theta: 0.0, r1: 0.672018, r2: 0.672018}   # assumed: on the nominal
  qdot: {x1: 2.6, x2: 2.6, phi: 3.868941}                                        # assumed: at speed
controller:
  type: lqr
  flavour: constant
  feedforward: false
  reference: {type: line, start: [0.0, 1.25], heading: 0.0, speed: 2.6}   # axle centre; speed assumed
  # assumed: d weighted so that |d| stays on the half axle (1.25 m): max 1.18 m on the bump
  Q: {y1: 100.0, y2: 100.0, theta: 100.0, x1: 10.0, x2: 10.0, d: 1000.0, default: 1.0}
  R: {default: 0.01}                                                                  # assumed
  exclude: [lambda_1, lambda_2, lambda_3, lambda_4, lambda_5, lambda_6, lambda_7, lambda_8,
            phi, alpha, alpha_dot]
  gain_dt: 0.5            # assumed: a straight line, one gain
horizon: {t_end: 30.0, dt: 0.02}   # assumed: 22 s past the bump (the thesis: 50 s from rest)
solver: {method: cvodes_bdf, rtol: 1.0e-8, atol: 1.0e-10}
