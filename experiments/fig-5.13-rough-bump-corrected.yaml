# Thesis Fig. 5.13, open-loop bump rejection: the run of
# fig-5.13-rough-bump-uncorrected.yaml with the disk offset d_d(t) moved to cancel the
# heading change the bump causes. d_d(t) is a sum of Gaussian pulses 0.25 s apart from
# 1 s before the wheels meet the bump to 2 s after they leave it, their weights
# computed at build time (pipeline/control/ctrl_bump_correction.py): the uncorrected run
# is simulated, then Gauss-Newton steps, each one simulation of the model, minimise
# the heading error (weight 1 after the bump, 0.02 on it: the swings on the bump are
# left alone) and the lateral offset from the straight line of the start pose
# (0.2 rad/m), with a penalty 1e-2 on the squared weights (m^2).
# Nothing is typed in.
name: fig-5.13-rough-bump-corrected
description: Rough-terrain vehicle over a bump with the open-loop d correction (thesis Fig. 5.13)
extends: fig-5.13-rough-bump-uncorrected.yaml
controller:
  enabled: true
  basis: {spacing: 0.25, lead: 1.0, tail: 2.0}
  optimize: {iterations: 3, lateral_weight: 0.2, during_weight: 0.02, regularization: 1.0e-2, settle: 4.0}
