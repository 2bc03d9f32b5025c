# Beyond the thesis (issue 20): minimum-time variant of the Table 5.2 Dubins problem.
# As ext-optimal-sfeir-table-5.2 (same vehicle, spin law, damped d loop, bounds), but
# the final time T is a decision: reach the goal pose (10, 10, 0) as early as the
# bounded disk offset allows. Solved by `dde optimize`, replayed by `dde run`.
# ASSUMED (the thesis poses no optimization):
#   T free in [60, 214.06] s; objective T + 1e-6 * integral tau_d^2 dt (the small effort
#   term makes the optimum unique where the time does not depend on d_d);
#   |d_d|, |d| <= 0.525552 m (the thesis schedules' offset on the arcs);
#   mesh: 16 intervals over the first 1.87 % of T (the spin-up), then 105; Radau, degree 3;
#   initial guess: the replayed fixed-T optimum (results/ext-optimal-sfeir-table-5.2/replay,
#   feasible at T = 214.06 s; make reproduce solves that spec first: the file names sort so).
name: ext-optimal-sfeir-time
figure: "ext-5.2"
description: Minimum-time disk offset d_d(t) for the Table 5.2 Dubins problem (dde optimize)
extends: ext-optimal-sfeir-table-5.2.yaml
optimize:
  final_time: {free: true, lower: 60.0, upper: 214.06}
  guess: {run: results/ext-optimal-sfeir-table-5.2/replay}
  objective:
    time: 1.0
    effort: {tau_d: 1.0e-6}
