# Thesis Section 4.3 (Fig. 4.10, eqs. 4.34-4.35): static analysis of the 3D flexible
# disk on a constant slope eps. This file is the base of the series and is itself the
# eps = 0 run; fig-4.10-disk3d-static-NNdeg.yaml change only the slope.
# Quasi-static ("held") runs: the disk starts at rest with the flat-ground radius
# r(0) = r_i - m g / k and is held in place by the PD law 4.16 on phi with a constant
# set-point phi_d = 0 (no feedforward), so that it settles into the static equilibrium
# of Fig. 4.10. The figure reads the final radius (beside 4.35, r = r_i - m g cos eps / k)
# and the contact force along the slope per unit mass, |lambda_1| cos eps / m (beside
# 4.34, a = g sin eps: the acceleration gravity's along-slope component gives the mass).
# Constant slope: there is no plane terrain type, so an inclined plane is a `step` of
# very large width W = 1e4 m with z0 = -A, z1 = +A, A = W tan(eps) / 2:
# z = A tanh(2 x / W) ~ x tan(eps) near x = 0 (relative slope error < 1e-9, curvature < 1e-8 1/m
# where the disk sits, |x| < 0.1 m). ASSUMED construction, see the model's errata.
name: fig-4.10-disk3d-static-00deg
figure: "4.10"
description: 3D flexible disk held at rest on a constant slope of 0 deg (thesis 4.34-4.35)
model:
  name: flexible_disk_3d
  params: {m: 1.0, r_i: 1.0, k: 100.0, g: 9.81, mu: 10.0}   # thesis 4.2 (mu sign erratum)
formulation: {method: lambda_dot, gamma: 1.0}                # thesis 4.2
terrain: {type: step, z0: 0.0, z1: 0.0, direction: [1.0, 0.0], position: 0.0, width: 10000.0}   # eps = 0 deg
initial:
  q: {x: 0.0, y: 0.0, theta: 0.0, phi: 0.0}   # at rest; r(0) = r_i - m g / k (flat static radius)
controller:
  type: pd
  laws:
    tau_phi: {coordinate: phi, kp: 100.0, kd: 10.0, feedforward: 0.0,   # assumed: 4.16 gains
              desired: {type: constant, value: 0.0}}                     # assumed: hold phi = 0
horizon: {t_end: 10.0, dt: 0.01}   # assumed: radial (zeta 0.35) and rolling (zeta 0.39) modes settle in ~3 s
solver: {method: cvodes_bdf, rtol: 1.0e-10, atol: 1.0e-12}
