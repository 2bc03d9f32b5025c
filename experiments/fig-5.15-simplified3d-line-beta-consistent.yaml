# Figs. 5.15-5.16 with a consistent impulse: after the jump of beta the velocities are
# re-projected (least-norm) onto the velocity constraints N1-N3 (docs/errata.md).
extends: fig-5.15-simplified3d-line-beta.yaml
name: fig-5.15-simplified3d-line-beta-consistent
disturbances:
  - {t: 15.0, state: beta, impulse: 0.4, consistent: true}
