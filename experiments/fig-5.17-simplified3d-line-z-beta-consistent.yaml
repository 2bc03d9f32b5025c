# Figs. 5.17-5.18 with consistent impulses (velocities re-projected onto N1-N3).
extends: fig-5.17-simplified3d-line-z-beta.yaml
name: fig-5.17-simplified3d-line-z-beta-consistent
disturbances:
  - {t: 5.0, state: z, impulse: 0.1, consistent: true}
  - {t: 15.0, state: beta, impulse: 0.4, consistent: true}
