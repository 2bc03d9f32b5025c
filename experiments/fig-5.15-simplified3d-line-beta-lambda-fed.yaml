# Decomposition comparison (table-5.3-decompositions): the beta-impulse line run with
# the multiplier integrators lambda_1..3 and phi kept in the design, as the thesis'
# 15-state decomposition does. lambda integrates the constraint forces; the
# momentum-minus-impulse combinations are uncontrollable, so any transient leaves a
# permanent lambda error which the gain turns into a steady input and tracking offset.
extends: fig-5.15-simplified3d-line-beta.yaml
name: fig-5.15-simplified3d-line-beta-lambda-fed
controller:
  exclude: []
