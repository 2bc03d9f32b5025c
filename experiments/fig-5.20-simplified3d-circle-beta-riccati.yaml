# Fig. 5.20 with the Riccati-differential-equation (true TVLQR) gains.
extends: fig-5.20-simplified3d-circle-beta.yaml
name: fig-5.20-simplified3d-circle-beta-riccati
controller: {flavour: riccati}
