# Consistent beta impulse (Figs. 5.15-5.16) under the Riccati-differential-equation gains.
extends: fig-5.15-simplified3d-line-beta-consistent.yaml
name: fig-5.15-simplified3d-line-beta-consistent-riccati
controller: {flavour: riccati}
