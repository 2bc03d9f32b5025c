# Fig. 5.20 with a consistent beta impulse (velocities re-projected onto N1-N3).
extends: fig-5.20-simplified3d-circle-beta.yaml
name: fig-5.20-simplified3d-circle-beta-consistent
disturbances:
  - {t: 5.0, state: beta, impulse: 0.2, consistent: true}
