# The baseline the blended nominal replaces: the same Dubins path with the exact
# (jumping) curvature and the thesis' nominal (centre of mass on the path, the steady
# turn's z, beta at every instant: infeasible at the three joins, where beta-bar jumps).
# Same start, weights and gains as ext-dubins-simplified3d.
extends: ext-dubins-simplified3d.yaml
name: ext-dubins-simplified3d-unblended
description: Simplified 3D model, LQR along the exact Dubins path with the per-instant steady-turn nominal (baseline, beyond the thesis)
controller:
  reference: {type: dubins, start: [0.0, 0.0, 0.0], goal: [30.0, 30.0, 0.0], radius: 6.0,
              speed: 2.0, hold: 2.0, blend: 0.0, point: com}
horizon: {t_end: 23.77}   # the exact reference stops at the goal (23.775 s): end there
