# Figs. 5.17-5.18 with the Riccati-differential-equation (true TVLQR) gains.
extends: fig-5.17-simplified3d-line-z-beta.yaml
name: fig-5.17-simplified3d-line-z-beta-riccati
controller: {flavour: riccati}
