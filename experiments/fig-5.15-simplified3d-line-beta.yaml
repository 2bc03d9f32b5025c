# Thesis Figs. 5.15-5.16: the line run of Fig. 5.14 with an impulse of 0.4 rad on the
# inclination beta at t = 15 s (thesis values). Raw jump: the velocities are left as
# they are, so the velocity constraints are violated (by ~1.5 m/s) until Baumgarte
# stabilization pulls them back; see the -consistent variant for the projected jump.
extends: fig-5.14-simplified3d-line.yaml
name: fig-5.15-simplified3d-line-beta
figure: "5.15"
description: Simplified 3D model, LQR on a line, beta impulse 0.4 rad at 15 s (Figs. 5.15-5.16)
disturbances:
  - {t: 15.0, state: beta, impulse: 0.4, consistent: false}
