# Consistent beta impulse on the circle (Fig. 5.20) under the Riccati-differential-equation gains.
extends: fig-5.20-simplified3d-circle-beta-consistent.yaml
name: fig-5.20-simplified3d-circle-beta-consistent-riccati
controller: {flavour: riccati}
