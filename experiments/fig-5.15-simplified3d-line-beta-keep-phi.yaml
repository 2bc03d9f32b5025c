# Decomposition comparison: lambda_1..3 left out, phi kept in the design (12 states).
# One rolling relation between x, phi and z is then uncontrollable: the lifted gain
# cannot remove its share of an along-track error.
extends: fig-5.15-simplified3d-line-beta.yaml
name: fig-5.15-simplified3d-line-beta-keep-phi
controller:
  exclude: [lambda_1, lambda_2, lambda_3]
