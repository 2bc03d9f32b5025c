# The open-loop counterpart of ext-dubins-rough-field-lqr (beyond the thesis, issue 19):
# the thesis' Dubins schedule (rough_dubins, as fig-5.11-rough-dubins-flat, whose
# comments give the reasons for its assumed values) over the same five bumps. Its plan
# uses the turning radius the model reaches with d_turn = 1 m (about 12.5 m), so its
# path is not the LQR's 15 m path and its wheels meet the bumps differently; the
# comparison is of what each method makes of the same ground. The planner's probe runs
# start at the origin on this terrain too.
name: ext-dubins-rough-field-open
description: Rough-terrain vehicle, the thesis' open-loop Dubins schedule over the five bumps (beyond the thesis)
model:
  name: rough_terrain_vehicle
  params: {m_d: 4.0, m_1: 0.5, m_2: 0.5, r_ini: 0.75, r_d: 0.4, k: 250.0, mu: 12.0, g: 9.81,
           l: 2.5, traction_sign: 1.0}
formulation: {method: lambda_dot, alpha: 12.0, beta: 12.0, gamma: 12.0}
terrain:   # as ext-dubins-rough-field-lqr
  type: sum
  terms:
    - {type: gaussian, center: [6.33, 0.03], amplitude: 0.2, sigma: [1.0, 0.8]}
    - {type: gaussian, center: [11.05, 6.82], amplitude: 0.15, sigma: [1.0, 0.8]}
    - {type: gaussian, center: [16.16, 13.31], amplitude: 0.2, sigma: [1.0, 0.8]}
    - {type: gaussian, center: [15.22, 21.76], amplitude: 0.15, sigma: [1.0, 0.8]}
    - {type: gaussian, center: [22.14, 26.28], amplitude: 0.2, sigma: [1.0, 0.8]}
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
