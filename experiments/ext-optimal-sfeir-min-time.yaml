# Beyond the thesis (issue 20): the minimum-time variant of the Table 5.2 Dubins problem
# (ext-optimal-sfeir-table-5.2.yaml): the shortest T at which the optimal d_d(t) still
# brings the vehicle to the goal pose (10, 10, 0), with the same vehicle, spin law,
# d loop and |d| <= 0.525552 m. Solved by `dde optimize` as a sequence of fixed-T
# problems (final_time.search: bisection): T = 214.06 s (the corrected plan's arrival,
# feasible) first, then bisection towards 150 s, each probe warm-started from the last
# optimum compressed in time; a probe IPOPT solves is an upper bound of the minimum
# time, any other is taken as infeasible. Each probe minimizes the same effort. A
# single NLP with T free did not converge (docs/optimize.md).
# Verified by replaying the optimum at the final T with `dde run` (CVODES) in
# results/ext-optimal-sfeir-min-time/replay/.
# ASSUMED (the thesis poses no optimization): as ext-optimal-sfeir-table-5.2.yaml;
#   search down to 150 s (the straight-line distance 14.1 m at the vehicle's cruise
#   speed of about 0.07 m/s takes longer than 150 s... the bound is only the bracket's
#   lower end); bracket width 2 s.
name: ext-optimal-sfeir-min-time
figure: "ext-min-time"
description: Minimum-time d_d(t) for the Table 5.2 Dubins problem (dde optimize, bisection on T)
extends: ext-optimal-sfeir-table-5.2.yaml
optimize:
  objective:
    effort: {tau_d: 1.0e-6}
    time: 1.0
  final_time: {free: true, search: bisection, lower: 150.0, tolerance: 2.0}
  ipopt: {max_iter: 200, tol: 1.0e-8, mumps_scaling: 0, mumps_permuting_scaling: 0,
          hessian_approximation: limited-memory}
  # make reproduce QUICK=1: the coarse mesh and a 16 s bracket (3 fixed-T problems)
  quick: {mesh: [[0.0186863, 4], [1.0, 24]],
          final_time: {free: true, search: bisection, lower: 150.0, tolerance: 16.0}}
