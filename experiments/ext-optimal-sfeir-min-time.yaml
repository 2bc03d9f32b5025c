# Beyond the thesis (issue 20, issue 29): the minimum-time variant of the Table 5.2 Dubins
# problem (ext-optimal-sfeir-table-5.2.yaml): the shortest T at which the optimal d_d(t)
# still brings the vehicle to the goal pose (10, 10, 0), with the same vehicle, spin law,
# d loop, |d| <= 0.525552 m and d_d piecewise linear on the same 56 intervals. Solved by
# `dde optimize` as one NLP with T a decision (objective T + 1e-6 * integral tau_d^2 dt),
# started from the fixed-T optimum at T = 214.06 s (solved first: the Table 5.2 problem;
# not read from its result, so that the answer does not depend on which entry of
# make reproduce finished first); the bisection over fixed-T problems only if that NLP
# fails (optimize.json says so).
# The minimum-time optimum is a slalom: d_d swings between its bounds (the disk on the
# inner side of a turn gains speed, docs/optimize.md), and every swing excites the
# wheel-radius mode (0.58 s period) that 4 s intervals do not resolve: its replay on the
# spec's mesh misses the goal by 0.1 m. The mesh is refined where the replay's defects
# reach the goal (optimize.refine; d_d keeps its 56 polynomials, so the problem is the
# same, more accurately integrated), until the replay ends within the issue's 1e-3 m,
# without any terminal correction (each refinement re-solves the free-T NLP on a mesh of
# hundreds of intervals: a tighter tolerance costs a round of minutes).
# Verified by replaying the optimum with `dde run` (CVODES) in
# results/ext-optimal-sfeir-min-time/replay/.
# ASSUMED (the thesis poses no optimization): as ext-optimal-sfeir-table-5.2.yaml; T in
#   [150, 214.06] s; at most 4 refinements.
# Measured: docs/optimize.md, "Shipped problems".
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
