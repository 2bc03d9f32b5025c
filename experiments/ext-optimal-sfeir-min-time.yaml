# Beyond the thesis (issue 20, issue 29): the minimum-time variant of the Table 5.2 Dubins
# problem (ext-optimal-sfeir-table-5.2.yaml): the shortest T at which the optimal d_d(t)
# still brings the vehicle to the goal pose (10, 10, 0), with the same vehicle, spin law,
# d loop, |d| <= 0.525552 m and d_d piecewise linear on the same 56 intervals.
# REGULARIZED: the objective is T + 1e-4 * integral tau_d^2 dt + 30 * integral (d d_d/dt)^2 dt,
# so T is the minimum of that objective, not the model's shortest arrival. Without the
# rate term the optimum is a slalom (d_d swings between its bounds: the disk on the inner
# side of a turn gains speed, docs/optimize.md), every swing's kinks excite the
# wheel-radius mode (0.58 s period) that 4 s intervals do not resolve, and its replay on
# this mesh missed by 0.1 m (T = 165.7 s; four refinements to 552 intervals reached
# 4e-4 m at T = 163.5 s, 45 x the Table 5.2 solve). Regularized, the optimum weaves
# gently and replays on the spec's own 56 intervals.
# Solved by `dde optimize` as one NLP with T a decision, from the spec's guess (the
# corrected schedule's run; warm_start: false, not the fixed-T optimum first: the same
# optimum in 41 iterations against 22 + 32, a quarter less time); the bisection over fixed-T problems only if that NLP fails
# (optimize.json says so); the mesh refined by the replay only if it misses 1e-3 m or
# passes |d| <= 0.525552 m (optimize.refine; measured: it does not).
# Verified by replaying the optimum with `dde run` (CVODES) in
# results/ext-optimal-sfeir-min-time/replay/.
# ASSUMED (the thesis poses no optimization): as ext-optimal-sfeir-table-5.2.yaml; T in
#   [150, 214.06] s;
#   rate weight 30 s^-1 per (m/s)^2 on d_d: the smallest of those measured (1, 10, 30, 100)
#   whose optimum replays within 1e-3 m on 56 intervals with the effort below (10: 3.5e-3 m;
#   100: a slower optimum, T = 195.7 s, 3.4e-3 m); it costs 10.95 of the objective;
#   effort weight 1e-4 on tau_d (Table 5.2: 1e-6): damps the jump of d_d at t = 0 (d(0) = 0,
#   a 0.04 s transient of the d loop inside the first 0.2 s interval, the largest defect
#   with 1e-6: the replay missed by 3.0e-3 m); 2.59 of the objective. The effort alone is
#   no regularization: up to 1e-3 the optimum is the slalom (0.023 m at 1e-3), from
#   1.5e-3 a smooth one slower than issue 20's 191.04 s (194.5 s);
#   back_off 1 mm on d: the NLP keeps |d| <= 0.524552 m at its collocation points; the
#   replay's d overshoots them by 0.55-0.6 mm where d_d's ramps meet the bound (kinks
#   between points 4 s apart); the replay is held to 0.525552 m;
#   at most 4 refinements (a check, not expected to run).
# Measured (python -m dde.bench.optimize --only min-time, load average 0.5-0.6 on the
#   shared 2 cores): T = 174.29 s, 41 IPOPT iterations, solve 2.72 s against the Table 5.2
#   solve 1.81 s (x 1.50; repeated: 1.41-1.54, and 1.08-1.12 at load 2-4; with the fixed-T
#   warm start, warm_start: true, 1.97-2.11); replay 6.3e-4 m from the goal without
#   refinement or correction, max |d| = 0.52508 m. docs/optimize.md, "Shipped problems".
name: ext-optimal-sfeir-min-time
figure: "ext-min-time"
description: Minimum-time d_d(t) for the Table 5.2 Dubins problem (dde optimize, T a decision)
extends: ext-optimal-sfeir-table-5.2.yaml
optimize:
  objective:
    effort: {tau_d: 1.0e-4}
    rate: {d_desired: 30.0}
    time: 1.0
  back_off: {d: 1.0e-3}
  final_time: {free: true, search: direct, warm_start: false, lower: 150.0, upper: 214.06,
               tolerance: 2.0}
  refine: {tolerance: 1.0e-3, rounds: 4}
  ipopt: {max_iter: 300, tol: 1.0e-8, mumps_scaling: 0, mumps_permuting_scaling: 0}
  # make reproduce QUICK=1: the spec's own mesh (one NLP of 56 intervals is the cheap
  # solve now; the coarse 28-interval mesh missed by 1.9 m and cost a refinement, 9.3 s
  # against 3.5 s), at most one refinement
  quick: {mesh: [[0.0186863, 16], [1.0, 40]], refine: {tolerance: 1.0e-3, rounds: 1}}
