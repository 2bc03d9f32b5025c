# The open-loop counterpart of ext-rough-field-lqr (beyond the thesis, issue 19): the
# thesis' law over the same six-bump field: the PD laws 5.43 with the disk held centred
# (d_d = 0) and alpha_d = -20 t, spun up from rest as fig-5.13-rough-bump-uncorrected,
# whose comments give the reasons for the assumed values. Nothing corrects the heading.
name: ext-rough-field-open
description: Rough-terrain vehicle over the six-bump field, open loop, disk centred (beyond the thesis)
model:
  name: rough_terrain_vehicle
  params: {m_d: 4.0, m_1: 0.5, m_2: 0.5, r_ini: 0.75, r_d: 0.4, k: 250.0, mu: 12.0, g: 9.81,
           l: 2.5, traction_sign: 1.0}
formulation: {method: lambda_dot, alpha: 12.0, beta: 12.0, gamma: 12.0}
terrain:   # as ext-rough-field-lqr
  type: sum
  terms:
    - {type: gaussian, center: [10.0, 0.0], amplitude: 0.3, sigma: [1.0, 0.8]}
    - {type: gaussian, center: [16.0, 2.5], amplitude: 0.4, sigma: [1.2, 0.8]}
    - {type: gaussian, center: [22.0, 1.25], amplitude: 0.25, sigma: [1.5, 2.0]}
    - {type: gaussian, center: [28.0, -0.2], amplitude: 0.2, sigma: [0.8, 0.8]}
    - {type: gaussian, center: [33.0, 2.8], amplitude: 0.35, sigma: [1.0, 1.0]}
    - {type: gaussian, center: [40.0, 0.3], amplitude: 0.15, sigma: [2.0, 1.0]}
initial:
  q: {x1: 0.0, y1: 0.0, x2: 0.0, y2: 2.5, theta: 0.0}   # as fig-5.13: axle centre at (0, 1.25), at rest
controller:
  type: bump_correction
  enabled: false              # c = 0: d_d = 0
  alpha_rate: -20.0           # assumed (as fig-5.13)
  gains: {kp_alpha: 100.0, kd_alpha: 10.0, ff_alpha: 1.0, kp_d: 10000.0, kd_d: 100.0, ff_d: 1.0}  # Table 5.3, 5.43
horizon: {t_end: 30.0, dt: 0.02}   # assumed
solver: {method: cvodes_bdf, rtol: 1.0e-8, atol: 1.0e-10}
