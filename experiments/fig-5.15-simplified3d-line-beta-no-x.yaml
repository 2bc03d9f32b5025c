# Decomposition comparison: lambda_1..3, phi and the along-track position x left out
# (10 states): only lateral motion, heading, lean, height and rates are regulated.
extends: fig-5.15-simplified3d-line-beta.yaml
name: fig-5.15-simplified3d-line-beta-no-x
controller:
  exclude: [lambda_1, lambda_2, lambda_3, phi, x]
