# Decomposition comparison on the circle: all 15 states in the design (lambda fed back).
# On the circle the nominal lambda_3 grows linearly (steady centripetal impulse).
extends: fig-5.19-simplified3d-circle.yaml
name: fig-5.19-simplified3d-circle-lambda-fed
controller:
  exclude: []
