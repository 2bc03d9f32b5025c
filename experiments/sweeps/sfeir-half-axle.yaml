# Sweep: sensitivity of Table 5.2 to the Sfeir half axle L (thesis Section 5.1.2).
# L is not in the thesis; dde uses L = 0.675 m, CALIBRATED so that the corrected arc
# time comes out near the thesis' 22.1323 s (docs/errata.md, "Why L = 0.675 m"). This
# sweep reruns the uncorrected and the corrected Dubins runs of Figs. 5.6-5.7 for
# L in [0.25, 1.0] m and the figure fig-sweep-sfeir-L plots Table 5.2's position errors
# (distance of the pose at the planned arrival from the goal (10, 10)) against L.
# 8 values x 2 corrections = 16 runs (a few seconds each).
#
#   dde sweep experiments/sweeps/sfeir-half-axle.yaml     # -> results/sfeir-half-axle/
#
# ASSUMED: every other value as in fig-5.6-sfeir-dubins-*.yaml, including
# alpha_rate and d_turn (fitted at L = 0.675 m) and J_b1 = 0.486875 kg m^2 (the
# two-hoop value at L = 0.675 m; a grid sweep cannot move it with L). With a different
# L the same d_turn gives a different static tilt and turning radius, so the planner
# draws a different Dubins path to the same goal.
name: sfeir-half-axle-point
figure: null
description: one point of the Sfeir half-axle sweep (fig-sweep-sfeir-L, Table 5.2 sensitivity)
extends: ../fig-5.6-sfeir-dubins-corrected.yaml
outputs: {rerun: false}
controller:
  probe: {t_straight: 15.0, t_turn: 60.0, dt: 0.05}   # assumed: longer than the thesis runs' 25 s, so that the turn speed settles at every L (at L = 0.25 m it has not after 25 s)
sweep:
  name: sfeir-half-axle
  method: grid
  parameters:
    model.params.L: [0.25, 0.375, 0.5, 0.6, 0.675, 0.75, 0.875, 1.0]   # m; dde's calibrated value 0.675
    controller.correction: [uncorrected, corrected]
