# Thesis Figs. 5.11-5.12: the rough-terrain vehicle (Section 5.2, eqs. 5.20-5.43) on
# flat terrain following a circle-line-circle Dubins path from (0, 0, 0) to (30, 30, 0).
# Fig. 5.11 plots d, alpha_dot and phi_dot of this run, Fig. 5.12 its x-y path
# against the Dubins path (thesis: the vehicle ends at (29.3948, 29.3167)).
# The controller (rough_dubins, pipeline/control/ctrl_bump_correction.py) holds the
# disk centred for t_hold while the speed settles, then moves it to -d_turn (left arc),
# 0 (straight) and +d_turn (right arc) with durations planned on the Dubins path
# (dde.paths) for the turning radius and speeds that the model itself reaches,
# measured at build time by a short simulation (spin-up, then a steady turn at d_turn):
# nothing is typed in. The vehicle position is the axle centre P_c (5.23), which
# starts at (0, 0): wheel 1 (right) at y = -l/2, wheel 2 (left) at y = +l/2.
# Parameters as table-5.3-rough-rest.yaml (k = 250 N/m changed, l = 2.5 m assumed).
# ASSUMED (the thesis gives none): alpha_d = -10 t rad/s (forward speed ~1.3 m/s),
# d_turn = 1.0 m (0.8 of the half axle; static turning radius 12.5 m), t_hold = 3 s,
# tanh steps of d_d 1 s wide, probe 10 s straight + 20 s turn.
name: fig-5.11-rough-dubins-flat
figure: "5.11-5.12"
description: Rough-terrain vehicle on flat ground, Dubins circle-line-circle to (30, 30, 0) (thesis 5.2.3)
model:
  name: rough_terrain_vehicle
  params: {m_d: 4.0, m_1: 0.5, m_2: 0.5, r_ini: 0.75, r_d: 0.4, k: 250.0, mu: 12.0, g: 9.81,
           l: 2.5, traction_sign: 1.0}
formulation: {method: lambda_dot, alpha: 12.0, beta: 12.0, gamma: 12.0}
terrain: {type: flat}
initial:
  q: {x1: 0.0, y1: -1.25, x2: 0.0, y2: 1.25, theta: 0.0}   # axle centre at the origin, at rest
controller:
  type: rough_dubins
  goal: [30.0, 30.0, 0.0]     # thesis 5.2.3
  alpha_rate: -10.0           # assumed
  d_turn: 1.0                 # assumed
  t_hold: 3.0                 # assumed
  gains: {kp_alpha: 100.0, kd_alpha: 10.0, ff_alpha: 1.0, kp_d: 10000.0, kd_d: 100.0, ff_d: 1.0}  # Table 5.3, 5.43
  transition: 1.0
  probe: {t_straight: 10.0, t_turn: 20.0, dt: 0.05}
horizon: {t_end: 45.0, dt: 0.05}   # the plan arrives at ~33 s
solver: {method: cvodes_bdf, rtol: 1.0e-8, atol: 1.0e-10}
