# Decomposition comparison: all 15 states in the design, Riccati-differential-equation gains.
extends: fig-5.15-simplified3d-line-beta-lambda-fed.yaml
name: fig-5.15-simplified3d-line-beta-lambda-fed-riccati
controller: {flavour: riccati}
