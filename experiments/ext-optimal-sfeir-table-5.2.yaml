# Beyond the thesis (issue 20): the optimal disk-offset set-point d_d(t) for the
# Table 5.2 Dubins problem, against the thesis' hand-timed schedules
# (fig-5.6-sfeir-dubins-uncorrected / -corrected). Same vehicle, formulation, spin
# law (5.18 on alpha) and d loop (kp_d = 10000 on d_d - d) as the corrected run; only
# d_d(t) is chosen, by direct collocation on the formulated lambda_dot system
# (19 states), so that the vehicle is at the goal pose (10, 10, 0) at T.
# Solved by `dde optimize`; verified by replaying the optimum with `dde run` (CVODES)
# in results/ext-optimal-sfeir-table-5.2/replay/.
# ASSUMED (the thesis poses no optimization):
#   T = 214.06 s, the corrected schedule's planned arrival (so both end at the same time);
#   |d_d| <= 0.525552 m and |d| <= 0.525552 m: the offset the thesis' schedules use on
#   the arcs (d_turn of fig-5.6), the thesis' largest |d|;
#   objective: effort 1e-6 * integral tau_d^2 dt (the d force; tau_alpha is the spin law);
#   the d loop critically damped, kd_d = 2 sqrt(kp_d m_d) = 800 N s/m (the thesis' kd_d = 0
#   leaves a 4 Hz undamped oscillation that no affordable mesh resolves, so the optimum
#   would not survive the replay); the spin law and kp_d as in Table 5.1;
#   d_d continuous and piecewise linear; mesh: 16 intervals of 0.25 s over the spin-up
#   (first 4 s), then 40 of about 5.2 s; Radau points, degree 3; implicit collocation
#   of the lambda_dot DAE (accelerations and multipliers' rates at the collocation
#   points, the mass-matrix form as equalities), exact Hessian; the mesh refined by
#   the replay if it missed the goal by more than 1e-4 m (a tenth of the issue's 1e-3 m;
#   measured: it does not, 3.4e-5 m);
#   initial guess: the corrected schedule's run.
name: ext-optimal-sfeir-table-5.2
figure: "ext-5.2"
description: Optimal disk offset d_d(t) for the Table 5.2 Dubins problem (dde optimize)
extends: fig-5.6-sfeir-dubins-corrected.yaml
horizon: {t_end: 214.06, dt: 0.05}
controller:
  gains: {kp_alpha: 5.0, kd_alpha: 1.0, ff_alpha: 1.0, kp_d: 10000.0, kd_d: 800.0}
optimize:
  scheme: radau
  degree: 3
  transcription: implicit
  mesh: [[0.0186863, 16], [1.0, 40]]   # 4 s / 214.06 s
  inputs:
    d_desired: {shape: polynomial, degree: 1, continuous: true, lower: -0.525552, upper: 0.525552}
  objective:
    effort: {tau_d: 1.0e-6}
  terminal: {x: 10.0, y: 10.0, theta: 0.0}
  bounds: {d: [-0.525552, 0.525552]}
  guess: controller
  refine: {tolerance: 1.0e-4, rounds: 3}
  ipopt: {max_iter: 300, tol: 1.0e-8, mumps_scaling: 0, mumps_permuting_scaling: 0}
  quick: {mesh: [[0.0186863, 4], [1.0, 24]], refine: {tolerance: 1.0e-3, rounds: 1}}   # QUICK=1
