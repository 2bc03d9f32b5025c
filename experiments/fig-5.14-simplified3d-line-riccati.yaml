# Fig. 5.14 with the true time-varying LQR (Riccati differential equation 3.47
# integrated backwards) instead of the thesis' frozen-time gains.
extends: fig-5.14-simplified3d-line.yaml
name: fig-5.14-simplified3d-line-riccati
controller: {flavour: riccati}
