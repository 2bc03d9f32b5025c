# Fig. 5.19 with the Riccati-differential-equation (true TVLQR) gains.
extends: fig-5.19-simplified3d-circle.yaml
name: fig-5.19-simplified3d-circle-riccati
controller: {flavour: riccati}
