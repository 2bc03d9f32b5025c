# Beyond the thesis (issue 20): the minimum-time variant of the Table 5.2 Dubins problem
# (ext-optimal-sfeir-table-5.2.yaml): the shortest T at which the optimal d_d(t) still
# brings the vehicle to the goal pose (10, 10, 0), with the same vehicle, spin law,
# d loop and |d| <= 0.525552 m. Solved by `dde optimize` as a sequence of fixed-T
# problems (final_time.search: bisection): T = 214.06 s (the corrected plan's arrival,
# feasible) first, then bisection towards 150 s, each probe warm-started from the last
# optimum compressed in time; a probe IPOPT solves is an upper bound of the minimum
# time, any other is taken as infeasible. Each probe minimizes the same effort. A
# single NLP with T free did not converge (docs/optimize.md).
# The optimum at the final T is then corrected by its replay (optimize.correction): the
# 2 s mesh does not resolve the wheel-radius mode (0.58 s period), so the plain optimum's
# replay ends 2.46e-3 m from the goal and passes |d| <= 0.525552 m by 0.8 mm; the NLP is
# solved again with its targets shifted by the replay's miss (Broyden) and the d bound
# tightened by the replay's excursion, until the replay meets both.
# Verified by replaying the optimum at the final T with `dde run` (CVODES) in
# results/ext-optimal-sfeir-min-time/replay/.
# ASSUMED (the thesis poses no optimization): as ext-optimal-sfeir-table-5.2.yaml;
#   the search's lower end 150 s (only the bracket's start; no probe there is solved),
#   bracket width 2 s; 200 IPOPT iterations per probe (a probe that reaches them counts
#   as not solved, so the result is an upper bound of the minimum time on this mesh);
#   correction tolerance 1e-4 (a tenth of the issue's 1e-3 m), at most 4 more NLPs.
# Measured (docs/optimize.md, "Shipped problems"): T = 191.04 s after 7 fixed-T problems
# (182.03 s and 190.04 s stopped at the iteration limit); 2 correction rounds (38 + 74
# IPOPT iterations); replayed endpoint error 2.7e-5 m, replayed max |d| 0.525527 m.
name: ext-optimal-sfeir-min-time
figure: "ext-min-time"
description: Minimum-time d_d(t) for the Table 5.2 Dubins problem (dde optimize, T a decision)
extends: ext-optimal-sfeir-table-5.2.yaml
optimize:
  objective:
    effort: {tau_d: 1.0e-6}
    time: 1.0
  final_time: {free: true, search: direct, lower: 150.0, upper: 214.06, tolerance: 2.0}
  refine: {tolerance: 1.0e-4, rounds: 3}
  ipopt: {max_iter: 300, tol: 1.0e-8, mumps_scaling: 0, mumps_permuting_scaling: 0}
