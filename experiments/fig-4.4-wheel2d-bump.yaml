# Thesis Figs. 4.3-4.4: the 2D flexible wheel over the Gaussian bump 4.18,
# f(x) = exp(-(x - 10)^2 / 2), same PD law and parameters as Fig. 4.2.
name: fig-4.4-wheel2d-bump
figure: "4.4"
description: 2D flexible wheel over the Gaussian bump 4.18 (thesis Figs. 4.3-4.4)
extends: fig-4.2-wheel2d-flat.yaml
terrain: {type: gaussian, center: [10.0, 0.0], amplitude: 1.0, sigma: [1.0, 1.0]}
horizon: {t_end: 40.0, dt: 0.01}   # assumed: long enough to cross the bump at x = 10 (r ~ 0.9, 0.5 rad/s)
