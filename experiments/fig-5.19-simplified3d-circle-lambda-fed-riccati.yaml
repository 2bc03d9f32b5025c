# Decomposition comparison on the circle: all 15 states, Riccati-differential-equation gains.
extends: fig-5.19-simplified3d-circle-lambda-fed.yaml
name: fig-5.19-simplified3d-circle-lambda-fed-riccati
controller: {flavour: riccati}
