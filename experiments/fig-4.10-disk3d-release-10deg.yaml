# Thesis Section 4.3 (4.34): the 3D flexible disk RELEASED from rest on a constant slope of
# 10 deg (tau_phi = 0), to read 4.34 as the acceleration of the rolling disk. The figure takes
# the along-slope acceleration at release (mean over the first 10 ms, while phi_dot ~ 0 and
# the radius has not yet grown with speed): a rolling ring (all mass on the rim, J = m r^2)
# accelerates at g sin(eps) / (1 + J / (m r^2)) = g sin(eps) / 2, not the g sin(eps) of 4.34.
# Inclined plane as in fig-4.10-disk3d-static.yaml (step of width W = 1e4 m; assumed).
name: fig-4.10-disk3d-release-10deg
figure: "4.10"
description: 3D flexible disk released from rest on a constant slope of 10 deg (thesis 4.34)
model:
  name: flexible_disk_3d
  params: {m: 1.0, r_i: 1.0, k: 100.0, g: 9.81, mu: 10.0}   # thesis 4.2 (mu sign erratum)
formulation: {method: lambda_dot, gamma: 1.0}                # thesis 4.2
terrain: {type: step, z0: -881.6349035423249, z1: 881.6349035423249, direction: [1.0, 0.0], position: 0.0, width: 10000.0}
initial:
  q: {x: 0.0, y: 0.0, theta: 0.0, phi: 0.0}   # at rest; r(0) = r_i - m g / k (thesis 4.2)
controller: {type: constant}                   # released: no drive torque
horizon: {t_end: 1.0, dt: 0.001}   # assumed: only the acceleration at release is compared; the disk rolls < 1.3 m << W
solver: {method: cvodes_bdf, rtol: 1.0e-10, atol: 1.0e-12}
