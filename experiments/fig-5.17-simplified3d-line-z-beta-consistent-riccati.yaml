# Consistent z and beta impulses (Figs. 5.17-5.18) under the Riccati-differential-equation gains.
extends: fig-5.17-simplified3d-line-z-beta-consistent.yaml
name: fig-5.17-simplified3d-line-z-beta-consistent-riccati
controller: {flavour: riccati}
