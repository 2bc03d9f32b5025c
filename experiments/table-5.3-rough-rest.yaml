# Thesis Table 5.3 regenerated from this run's parameters, and the rest state of the
# rough-terrain vehicle (Section 5.2, eqs. 5.20-5.41) on flat ground: released with
# uncompressed wheels (r1 = r2 = r_i), disk centred and held by the PD law 5.43
# (d_d = 0, alpha_d = 0, Table 5.3 gains). The wheels settle at the static radii
# r_i - (m_i + m_d/2) g / k = 0.6519 m.
# Table 5.3: m_d = 4 kg, m_1 = m_2 = 0.5 kg, r_i = 0.75 m, disk radius 0.4 m,
# mu = -12 N s/m printed with -dD/dq_dot (ordinary positive damping, +12 here),
# gamma_1 = gamma_2 = gamma_3 = 12, kp_alpha = 100, kd_alpha = 10, kd_d = 100, kp_d = 10000.
# CHANGED: k = 250 N/m instead of the printed 25 N/m (25 gives a negative static
# radius, 0.75 - 2.5 * 9.81 / 25 = -0.23 m; docs/errata.md (Section 5.2)).
# ASSUMED (the thesis gives none): g = 9.81 m/s^2, axle length l = 2.5 m,
# traction_sign = +1 (erratum 5.31: the wheel nearer the disk has more traction).
name: table-5.3-rough-rest
figure: "Table 5.3"
description: Rough-terrain vehicle at rest on flat ground, disk centred; Table 5.3 parameters
model:
  name: rough_terrain_vehicle
  params:
    m_d: 4.0            # Table 5.3
    m_1: 0.5            # Table 5.3
    m_2: 0.5            # Table 5.3
    r_ini: 0.75         # Table 5.3 (r_i)
    r_d: 0.4            # Table 5.3 (disk radius)
    k: 250.0            # CHANGED: Table 5.3 prints 25 (negative static radius)
    mu: 12.0            # Table 5.3 (printed -12, sign erratum)
    g: 9.81             # assumed
    l: 2.5              # assumed axle length
    traction_sign: 1.0  # erratum 5.31 (-1 = printed sign)
formulation: {method: lambda_dot, alpha: 12.0, beta: 12.0, gamma: 12.0}   # 5.34-5.37, Table 5.3
terrain: {type: flat}
initial:
  q: {x1: 0.0, y1: 0.0, x2: 0.0, y2: 2.5, r1: 0.75, r2: 0.75}   # released uncompressed (assumed)
controller:
  type: pd
  laws:   # 5.43 with d_d = alpha_d = 0 (Table 5.3 gains, feedforward as printed)
    tau_alpha: {coordinate: alpha, kp: 100.0, kd: 10.0, feedforward: 1.0, desired: 0.0}
    tau_d: {coordinate: d, kp: 10000.0, kd: 100.0, feedforward: 1.0, desired: 0.0}
horizon: {t_end: 10.0, dt: 0.01}   # assumed: the dampers settle r within ~5 s
solver: {method: cvodes_bdf, rtol: 1.0e-10, atol: 1.0e-12}
