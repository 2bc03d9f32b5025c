# Base of the constraint-drift study (thesis Figs. 2.4, 2.5, 3.1, 3.2 made quantitative):
# the pendulum pushed by a small constant horizontal force tau_x = 0.05 N, 100 s at rtol 1e-6 so that the drift of each constraint treatment shows.
# Files starting with '_' are bases: `make reproduce` does not run them.
name: drift-pendulum-driven
figure: "drift"
description: constraint drift, the pendulum pushed by a small constant horizontal force tau_x = 0.05 N
model: {name: pendulum}
initial:
  q: {x: 0.29552020666133955, y: -0.955336489125606}
controller: {type: constant, inputs: {tau_x: 0.05}}   # assumed: 'a small torque' (issue text), value chosen
horizon: {t_end: 100.0, dt: 0.05}
solver: {method: cvodes_bdf, rtol: 1.0e-6, atol: 1.0e-8, max_residual: 1.0}
# gains 5/5/5 (alpha, beta, gamma) and sigma 5: assumed, the thesis gives no values for these systems
