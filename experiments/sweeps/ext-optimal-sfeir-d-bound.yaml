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
# mesh (about 10 s each). With a bound that is active the optimum swings d harder and
# the plain replay missed by more than the issue's 1e-3 m (d_max = 0.2 m: 1.6e-3 m), so
# each point is corrected by its replay (optimize.correction, docs/optimize.md) to 1e-4 m
# (a tenth of the issue's 1e-3 m) and inside its bound, with at most 4 more NLPs.
name: ext-optimal-sfeir-d-bound-point
figure: null
description: one point of the optimal-d_d sweep over the bound on d (Table 5.2 Dubins problem)
extends: ../ext-optimal-sfeir-table-5.2.yaml
optimize:
  inputs:
    d_desired: {lower: -1.0, upper: 1.0}
  correction: {tolerance: 1.0e-4, rounds: 4}
  # QUICK=1: the replay only checked (on the coarse mesh it misses by about 0.1 m, and
  # Broyden's shifts did not converge: 4 rounds, 60 s for a smoke test)
  quick: {mesh: [[0.0186863, 4], [1.0, 24]], correction: {rounds: 0}}
sweep:
  name: ext-optimal-sfeir-d-bound
  method: grid
  parameters:
    optimize.bounds.d: [[-0.2, 0.2], [-0.21, 0.21], [-0.22, 0.22], [-0.525552, 0.525552]]   # m
