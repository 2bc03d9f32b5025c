# Sfeir's single-actuator vehicle on flat terrain (thesis Section 5.1, eqs. 5.1-5.18):
# the part every Section 5.1 run shares. Runnable specs extend this file.
#
# Table 5.1: m_b = 1 kg, m_d = 16 kg, r_i = 0.25 m, disk radius 0.1 m, k = 1000 N/m,
# mu = -12 N s/m printed with -dD/dq_dot, i.e. ordinary positive damping +12 (erratum).
# ASSUMED (the thesis gives none), see docs/errata.md (Section 5.1) and `dde list models`:
#   g = 9.81 m/s^2; half axle length L = 0.675 m (sets the speed gain in turns, see
#   the errata); inertias from the geometry: body = two thin hoops m_b/2 of radius
#   r_i at +-L (J_b1 = m_b (r_i^2/2 + L^2), J_b2 = m_b r_i^2), disk = uniform disk of
#   radius 0.1 m (J_d1 = m_d R^2/4, J_d2 = m_d R^2/2);
#   spin_coupling = 1: disk spin energy 1/2 J_d2 (phi_dot + alpha_dot)^2 (erratum 5.6).
#   Formulation: the thesis' lambda_dot method with gamma = 1 (no gain given for 5.1).
#   Start pose (0, 0, 0) at rest, disk centred, wheels at the static radius
#   r_i - (m_b + m_d) g / 2k (the model's default r(0)).
#   Output grid 0.05 s; tolerances rtol 1e-8, atol 1e-10.
name: sfeir-base
model:
  name: sfeir_flat
  params:
    m_b: 1.0          # Table 5.1
    m_d: 16.0         # Table 5.1
    r_i: 0.25         # Table 5.1
    R_disk: 0.1       # Table 5.1 (disk radius)
    k: 1000.0         # Table 5.1
    mu: 12.0          # Table 5.1 (printed -12, sign erratum)
    g: 9.81           # assumed
    L: 0.675          # assumed: see docs/errata.md (Section 5.1)
    J_b1: 0.486875    # assumed: m_b (r_i^2/2 + L^2), two hoops at +-L
    J_b2: 0.0625      # assumed: m_b r_i^2
    J_d1: 0.04        # assumed: m_d R^2 / 4, uniform disk
    J_d2: 0.08        # assumed: m_d R^2 / 2, uniform disk
    spin_coupling: 1.0  # erratum 5.6 (0 = printed energy: the vehicle never moves)
formulation:
  method: lambda_dot  # the thesis' method (3.26)
  gamma: 1.0          # assumed
initial:
  q: {x: 0.0, y: 0.0, theta: 0.0}   # assumed start pose; r(0) = static radius (default)
horizon: {t_end: 250.0, dt: 0.05}    # thesis: 250 s; output grid assumed
solver: {method: cvodes_bdf, rtol: 1.0e-8, atol: 1.0e-10}
outputs: {hdf5: true, table: true, rerun: true}
