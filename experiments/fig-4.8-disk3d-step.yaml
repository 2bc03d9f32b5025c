# Thesis Figs. 4.8-4.9: the 3D flexible disk over the "2nd bump model", a smooth step
# from 0 to 0.5 along x. Same model, parameters and drive as fig-4.6-disk3d-gaussian
# (not `extends`: a merge would mix the Gaussian's keys into the step terrain).
# Terrain: z = 0.25 (1 + tanh(2 (x - 10) / w)).
# ASSUMED: the step's position x = 10 (where the Gaussian bump of 4.33 is) and its width
# w = 1 m (rise 12 % -> 88 % over 1 m, max slope 0.5, i.e. 26.6 deg, comparable to the
# Gaussian's 31 deg); the thesis prints only the heights 0 and 0.5 (Fig. 4.8).
# ASSUMED drive, as for Fig. 4.7: PD law 4.16 on phi, phi_d = 0.5 t, kp = 100, kd = 10.
name: fig-4.8-disk3d-step
figure: "4.8-4.9"
description: 3D flexible disk over a smooth step 0 -> 0.5 (thesis Figs. 4.8-4.9)
model:
  name: flexible_disk_3d
  params: {m: 1.0, r_i: 1.0, k: 100.0, g: 9.81, mu: 10.0, material_no_slip: 0.0}  # thesis 4.2; 4.25-4.26 as printed
formulation:
  method: lambda_dot   # the thesis' method (3.26)
  gamma: 1.0           # thesis 4.2 (4.31-4.32)
terrain: {type: step, z0: 0.0, z1: 0.5, direction: [1.0, 0.0], position: 10.0, width: 1.0}
initial:
  q: {x: 0.0, y: 0.0, theta: 0.0, phi: 0.0}   # thesis: all zero except r (default r_i - m g / k)
controller:
  type: pd
  laws:
    tau_phi: {coordinate: phi, kp: 100.0, kd: 10.0, feedforward: 1.0,   # assumed: 4.16 gains
              desired: {type: ramp, slope: 0.5}}                         # assumed: phi_d = 0.5 t
horizon: {t_end: 40.0, dt: 0.01}   # assumed: the step is reached at t ~ 22 s; 18 s to settle on the plateau
solver: {method: cvodes_bdf, rtol: 1.0e-9, atol: 1.0e-11}
