# Figs. 5.15-5.16 with the Riccati-differential-equation (true TVLQR) gains.
extends: fig-5.15-simplified3d-line-beta.yaml
name: fig-5.15-simplified3d-line-beta-riccati
controller: {flavour: riccati}
