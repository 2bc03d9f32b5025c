# Thesis Figs. 4.6-4.7: the 3D flexible disk (Section 4.2, 4.19-4.32) over the
# Gaussian bump 4.33, f(x, y) = exp(-(x - 10)^2 / 2 - y^2 / 2).
# Parameters of Section 4.2: m = 1, r_i = 1, k = 100 N/m, mu = 10 N s/m (printed
# -10, sign erratum), g = 9.81, gamma = 1. Initial state all zero except
# r(0) = r_i - m g / k (the model's default).
# ASSUMED drive: the thesis gives no control law for Section 4.2, starts at rest and
# says "the rotational velocity phi_dot [is] kept constant"; we use the PD law 4.16
# of Section 4.1 on phi with phi_d = 0.5 t (4.17), kp = 100, kd = 10, feedforward 1,
# i.e. phi_dot_d = 0.5 rad/s, a forward speed r phi_dot ~ 0.45 m/s. Chosen equal to the
# 2D run (fig-4.4) because the thesis calls the 3D and 2D results identical.
name: fig-4.6-disk3d-gaussian
figure: "4.6-4.7"
description: 3D flexible disk over the Gaussian bump 4.33, phi_d = 0.5 t (thesis Figs. 4.6-4.7)
model:
  name: flexible_disk_3d
  params: {m: 1.0, r_i: 1.0, k: 100.0, g: 9.81, mu: 10.0, material_no_slip: 0.0}  # 4.25-4.26 as printed
formulation:
  method: lambda_dot   # the thesis' method (3.26)
  gamma: 1.0           # thesis 4.2 (4.31-4.32); alpha, beta unused (no holonomic constraint)
terrain: {type: gaussian, center: [10.0, 0.0], amplitude: 1.0, sigma: [1.0, 1.0]}   # 4.33
initial:
  q: {x: 0.0, y: 0.0, theta: 0.0, phi: 0.0}   # thesis: all zero except r (default r_i - m g / k)
controller:
  type: pd
  laws:
    tau_phi: {coordinate: phi, kp: 100.0, kd: 10.0, feedforward: 1.0,   # assumed: 4.16 gains
              desired: {type: ramp, slope: 0.5}}                         # assumed: phi_d = 0.5 t
horizon: {t_end: 40.0, dt: 0.01}   # assumed: crosses the bump (x = 10 at t ~ 22 s) and settles after it
solver: {method: cvodes_bdf, rtol: 1.0e-9, atol: 1.0e-11}
