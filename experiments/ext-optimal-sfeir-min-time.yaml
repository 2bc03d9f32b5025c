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
#   the search's lower end 150 s (only the bracket's start; no probe there is solved),
#   bracket width 2 s; 200 IPOPT iterations per probe (a probe that reaches them counts
#   as not solved, so the result is an upper bound of the minimum time on this mesh).
# Measured (docs/optimize.md, "Shipped problems"): T = 191.04 s after 7 fixed-T problems
# (182.03 s and 190.04 s stopped at the iteration limit), replayed endpoint error
# 2.5e-3 m: the issue's 1e-3 m is missed on this mesh.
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
