# Sweep of an optimization (issue 20, beyond the thesis): the Table 5.2 Dubins problem of
# ext-optimal-sfeir-table-5.2.yaml solved by `dde optimize` for several bounds on the
# disk offset, |d| <= d_max. Each point is an optimization (collocation + IPOPT) and its
# replay by `dde run` (CVODES); the sweep table (results/ext-optimal-sfeir-d-bound/
# sweep.csv) has, per bound, IPOPT's statistics (ipopt_status, ipopt_iterations,
# objective = 1e-6 * integral tau_d^2 dt, constraint_violation, solve_s) and the
# replayed endpoint error (replay_position_error). A smaller d_max means a wider
# turning radius: the optimizer re-times the turns, at a higher effort.
#
#   dde sweep experiments/sweeps/ext-optimal-sfeir-d-bound.yaml   # -> results/ext-optimal-sfeir-d-bound/
#
# ASSUMED (the thesis poses no optimization): as in ext-optimal-sfeir-table-5.2.yaml,
# except that the set-point d_d is bounded at +-1 m only, so that the swept bound on the
# state d is the active one; d_max = 0.2, 0.21 and 0.22 m (the unbounded optimum reaches
# |d| = 0.230 m; on the quick mesh 0.175 m and below are infeasible: the goal cannot be
# reached in T with so wide a turning radius) and the thesis' 0.525552 m (d_turn,
# inactive). make reproduce QUICK=1 solves 0.2, 0.22 and 0.525552 m on the section's quick
# mesh. With a bound that is active the optimum swings d harder, and before issue 29 the
# plain replay missed by more than the issue's 1e-3 m (d_max = 0.2 m: 1.6e-3 m; the
# collocated d loop then fed forward half the set-point rate at every interval's last
# Radau point, docs/optimize.md): each point is now checked by its replay and the mesh
# refined where the replay's defects reach the goal (optimize.refine) until it ends
# within 1e-4 m (a tenth of the issue's 1e-3 m). Each point starts from the Table 5.2
# optimum (guess: {optimum: ...}; the spec's controller run when that is not there).
name: ext-optimal-sfeir-d-bound-point
figure: null
description: one point of the optimal-d_d sweep over the bound on d (Table 5.2 Dubins problem)
extends: ../ext-optimal-sfeir-table-5.2.yaml
optimize:
  inputs:
    d_desired: {lower: -1.0, upper: 1.0}
  guess: {optimum: results/ext-optimal-sfeir-table-5.2}
  refine: {tolerance: 1.0e-4, rounds: 3}
sweep:
  name: ext-optimal-sfeir-d-bound
  method: grid
  parameters:
    optimize.bounds.d: [[-0.2, 0.2], [-0.21, 0.21], [-0.22, 0.22], [-0.525552, 0.525552]]   # m
