# Beyond the thesis (issue 20): the disk-offset set-point d_d(t) that keeps the heading of
# the rough-terrain vehicle over the thesis Fig. 5.13 bump, against the thesis' open-loop
# correction (fig-5.13-rough-bump-corrected) and the uncorrected run
# (fig-5.13-rough-bump-uncorrected, final heading change -0.0439 rad).
# Same vehicle, terrain, formulation, solver and law 5.43 as those runs: the spin PD on
# alpha (alpha_d = -20 t) and the d PD (kp_d = 10000, kd_d = 100) around d_d(t); the
# bump_correction law with enabled: false is exactly this pd controller (a pd base is
# what dde optimize replays). Only d_d(t) is chosen, by Radau collocation on the
# formulated lambda_dot system (34 states), over a window of the 50 s run.
# Solved by `dde optimize`; verified by replaying the optimum with `dde run` (CVODES,
# the tolerances below) over the whole 50 s in results/ext-optimal-rough-bump/replay/.
# ASSUMED (the thesis poses no optimization; docs/optimize.md "The Fig. 5.13 bump"):
#   window [3.5, 10.5] s: wheel 1 meets the bump at 4.18 s and leaves it at 7.88 s (the
#     uncorrected run); 0.7 s lead, and 2.6 s after it, when the uncorrected heading
#     has settled (|theta_dot| < 1e-6 rad/s from 10 s). Before and after the window the
#     spec's law (d_d = 0) acts, so the optimum starts from the uncorrected run's state;
#   terminal conditions at 10.5 s: theta = 0 (the pre-bump heading), theta_dot = 0, d =
#     d_dot = 0 and beta = beta_dot = 0 (level axle, so r1 = r2 on flat ground): without
#     beta the axle still rocks at 10.5 s and the heading drifts by 1e-2 rad afterwards;
#   objective 100 * integral d_d^2 dt + 1e-3 * integral tau_d^2 dt over the window (the
#     thesis' design also penalizes the squared correction; the tau_d term keeps d_d
#     slow against the 8 Hz d loop, which a 0.1 s mesh cannot resolve: with the d_d term
#     alone IPOPT exploits that mode at the window end and the replay leaves the
#     optimizer there);
#   d_d continuous, piecewise linear, |d_d| <= 1 m (within the half axle 1.25 m);
#   mesh: 0.1 s intervals to 8.5 s, then 0.05 s to 10.5 s (where the terminal
#     conditions act); Radau points, degree 3; L-BFGS Hessian (finer or 0.025 s end
#     meshes and a smaller tau_d weight did not converge in 60+ iterations);
#   output grid dt = 0.01 s (the replay's effort is integrated on it);
#   initial guess: the uncorrected run (the spec's controller).
name: ext-optimal-rough-bump
figure: "ext-5.13"
description: Optimal disk offset d_d(t) keeping the heading over the Fig. 5.13 bump (dde optimize)
model:
  name: rough_terrain_vehicle
  params: {m_d: 4.0, m_1: 0.5, m_2: 0.5, r_ini: 0.75, r_d: 0.4, k: 250.0, mu: 12.0, g: 9.81,
           l: 2.5, traction_sign: 1.0}   # as fig-5.13-rough-bump-uncorrected (k, l: see there)
formulation: {method: lambda_dot, alpha: 12.0, beta: 12.0, gamma: 12.0}
terrain: {type: gaussian, center: [15.0, 0.0], amplitude: 0.8, sigma: [1.0, 0.8]}   # as fig-5.13
initial:
  q: {x1: 0.0, y1: 0.0, x2: 0.0, y2: 2.5, theta: 0.0}
controller:   # 5.43 with the gains of Table 5.3 and alpha_rate = -20 rad/s (as fig-5.13)
  type: pd
  laws:
    tau_alpha: {coordinate: alpha, kp: 100.0, kd: 10.0, feedforward: 1.0,
                desired: {type: ramp, slope: -20.0}}
    tau_d: {coordinate: d, kp: 10000.0, kd: 100.0, feedforward: 1.0, desired: 0.0}
horizon: {t_end: 50.0, dt: 0.01}   # thesis: 50 s; dt assumed (see above)
solver: {method: cvodes_bdf, rtol: 1.0e-8, atol: 1.0e-10}
optimize:
  scheme: radau
  degree: 3
  window: {start: 3.5, end: 10.5}
  mesh: [[0.7142857, 50], [1.0, 40]]   # 0.1 s to 8.5 s, then 0.05 s
  inputs:
    d_desired: {shape: polynomial, degree: 1, continuous: true, lower: -1.0, upper: 1.0}
  objective:
    effort: {d_desired: 100.0, tau_d: 1.0e-3}
  terminal: {theta: 0.0, theta_dot: 0.0, d: 0.0, d_dot: 0.0, beta: 0.0, beta_dot: 0.0}
  guess: controller
  transcription: implicit
  ipopt: {max_iter: 200, tol: 1.0e-6, acceptable_tol: 1.0e-4, acceptable_iter: 5,
          constr_viol_tol: 1.0e-9, acceptable_constr_viol_tol: 1.0e-9,
          mumps_scaling: 0, mumps_permuting_scaling: 0}   # exact Hessian (implicit rows)
  quick: {mesh: [[0.7142857, 25], [1.0, 20]]}   # make reproduce QUICK=1: 0.2 s, then 0.1 s
