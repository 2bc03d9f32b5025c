# Base of the constraint-drift study (thesis Figs. 2.4, 2.5, 3.1, 3.2 made quantitative):
# the rolling disk driven by small constant torques tau_phi = 0.05, tau_theta = 0.01 N m, 100 s at rtol 1e-6 so that the drift of each constraint treatment shows.
# Files starting with '_' are bases: `make reproduce` does not run them.
name: drift-disk-driven
figure: "drift"
description: constraint drift, the rolling disk driven by small constant torques tau_phi = 0.05, tau_theta = 0.01 N m
model: {name: rolling_disk}
initial:
  qdot: {x: 2.0, theta: 0.4, phi: 2.0}
controller: {type: constant, inputs: {tau_phi: 0.05, tau_theta: 0.01}}   # assumed: 'small torque', values chosen
horizon: {t_end: 100.0, dt: 0.05}
solver: {method: cvodes_bdf, rtol: 1.0e-6, atol: 1.0e-8, max_residual: 1.0}
# gains 5/5/5 (alpha, beta, gamma) and sigma 5: assumed, the thesis gives no values for these systems
