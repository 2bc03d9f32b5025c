# ext-dubins-simplified3d with a raw impulse of 0.4 rad on beta at t = 3.5 s, in the
# middle of the first (left) arc (2.0 s to 4.67 s), as Fig. 5.20 does on its circle
# with 0.2 rad. Assumed: the time and size (issue 19), raw jump (consistent: false, as
# fig-5.20: the velocity constraints are violated until Baumgarte pulls them back).
extends: ext-dubins-simplified3d.yaml
name: ext-dubins-simplified3d-beta
description: Simplified 3D model, LQR along the blended Dubins path, beta impulse 0.4 rad on the first arc (beyond the thesis)
disturbances:
  - {t: 3.5, state: beta, impulse: 0.4, consistent: false}   # assumed (issue 19)
