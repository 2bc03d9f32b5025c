# Thesis Figs. 5.17-5.18: the line run with an impulse of 0.1 m on the height z at
# t = 5 s and the beta impulse of 0.4 rad at t = 15 s (thesis values), both raw.
extends: fig-5.14-simplified3d-line.yaml
name: fig-5.17-simplified3d-line-z-beta
figure: "5.17"
description: Simplified 3D model, LQR on a line, z impulse 0.1 at 5 s and beta impulse 0.4 rad at 15 s (Figs. 5.17-5.18)
disturbances:
  - {t: 5.0, state: z, impulse: 0.1, consistent: false}
  - {t: 15.0, state: beta, impulse: 0.4, consistent: false}
