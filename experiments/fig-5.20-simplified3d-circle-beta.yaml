# Thesis Fig. 5.20: the circle run of Fig. 5.19 with an impulse of 0.2 rad on beta at
# t = 5 s (thesis values), raw: (a) z, (b) beta, (c) x-y path.
extends: fig-5.19-simplified3d-circle.yaml
name: fig-5.20-simplified3d-circle-beta
figure: "5.20"
description: Simplified 3D model, LQR on a circle, beta impulse 0.2 rad at 5 s (Fig. 5.20)
disturbances:
  - {t: 5.0, state: beta, impulse: 0.2, consistent: false}
