# The same run as fig-3.3-diffdrive-lqr with the true time-varying LQR (Riccati
# differential equation 3.47 integrated backwards) instead of the thesis'
# frozen-time gains, for the frozen/riccati comparison table.
extends: fig-3.3-diffdrive-lqr.yaml
name: fig-3.3-diffdrive-lqr-riccati
figure: "3.3"
controller: {flavour: riccati}
