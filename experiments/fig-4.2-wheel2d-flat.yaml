# Thesis Fig. 4.2: the 2D flexible wheel on flat ground under the PD law 4.16,
# theta_d = 0.5 t. Parameters of Section 4.1: m = 1, l0 = 1, k_tot = 100,
# g = 9.81, mu = 10 (printed -10, sign erratum), gamma = 1, kp = 100, kd = 10.
name: fig-4.2-wheel2d-flat
figure: "4.2"
description: 2D flexible wheel on flat ground, theta_d = 0.5 t (thesis 4.1, Fig. 4.2)
model:
  name: flexible_wheel_2d
  params: {m: 1.0, r0: 1.0, k: 100.0, g: 9.81, mu: 10.0}
formulation:
  method: lambda_dot
  gamma: 1.0          # thesis 4.1
terrain: {type: flat}
initial:
  q: {x: 0.0, theta: 0.0}   # r(0) defaults to the static radius r0 - m g / k
controller:
  type: pd
  laws:
    tau_theta: {coordinate: theta, kp: 100.0, kd: 10.0, feedforward: 1.0,
                desired: {type: ramp, slope: 0.5}}
horizon: {t_end: 5.0, dt: 0.005}   # assumed: the thesis plot shows a few seconds
solver: {method: cvodes_bdf, rtol: 1.0e-9, atol: 1.0e-11}
