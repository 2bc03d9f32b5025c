# Beyond the thesis (issue 19 part 3, docs/extensions.md "Monte Carlo"): the full
# Monte-Carlo study, closed loop. 100 random Dubins problems x 3 random rough fields =
# 300 runs of the 13-coordinate rough-terrain vehicle under the LQR of
# ext-dubins-rough-flat (frozen-time gains through tau_d, tau_alpha; its comments give
# the reasons for the weights, speed, blend and start on the nominal).
# Its open-loop counterpart is ext-montecarlo-open.yaml (the same 100 goals: the draws
# of goal[0..2] are the first three columns of the same seeded generator in both).
#
#   dde sweep experiments/sweeps/full/ext-montecarlo-lqr.yaml --jobs 2    # ~300 x 1 min CPU
#
# make reproduce runs the smaller experiments/sweeps/ext-montecarlo-lqr.yaml (same
# distribution and seed, fewer draws): this file is not in experiments/sweeps/ itself.
# Assumed (beyond the thesis):
#   - the start pose is fixed at (0, 0, 0), the vehicle arriving on it at speed (a Dubins
#     problem depends only on the goal relative to the start; the field is random anyway);
#     goal position uniform in [-21, 21] m x [-21, 21] m (so within 30 m of the start),
#     goal heading uniform in (-pi, pi)
#   - turning radius uniform in [15, 20] m: at 1.3 m/s the steady turn needs the disk
#     0.84 m (15 m) to 0.63 m (20 m) off centre; below ~10.3 m it is beyond the 1.25 m
#     half axle and at 12.5 m (1.01 m) too little axle is left for the feedback
#     (docs/extensions.md, section 3)
#   - fields: terrain random_bumps, 40 Gaussian bumps 0.05-0.2 m high, sigma 0.8-1.5 m,
#     centres uniform over [-40, 40] m x [-40, 40] m (the paths stay inside), seeds 1, 2, 3;
#     the controller does not know the relief (flat-ground nominal)
#   - horizon 115 s: the longest of the 100 paths is 141.9 m (109 s at 1.3 m/s) plus the
#     2 s straight before it; endpoint error at each path's own arrival time
#   - success: status ok (no constraint residual above solver.max_residual = 0.01, the
#     run stopped otherwise) and endpoint error <= 0.2 m (issue 19)
name: ext-montecarlo-lqr-point
figure: null
description: one point of the closed-loop Monte-Carlo study (random Dubins problem over a random rough field; beyond the thesis)
extends: ../../ext-dubins-rough-flat.yaml
terrain: {type: random_bumps, seed: 1, count: 40, x: [-40.0, 40.0], y: [-40.0, 40.0],
          amplitude: [0.05, 0.2], sigma: [0.8, 1.5]}
horizon: {t_end: 115.0, dt: 0.05}
outputs: {rerun: false}
sweep:
  name: ext-montecarlo-lqr-full
  method: monte_carlo
  count: 100
  seed: 19
  parameters:
    controller.reference.goal[0]: [-21.0, 21.0]         # m, uniform
    controller.reference.goal[1]: [-21.0, 21.0]         # m, uniform
    controller.reference.goal[2]: [-3.14159, 3.14159]   # rad, uniform
    controller.reference.radius: [15.0, 20.0]           # m, uniform (feasible range, above)
  grid:
    terrain.seed: [1, 2, 3]                             # three random rough fields
