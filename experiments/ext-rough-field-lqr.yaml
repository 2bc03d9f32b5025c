# Beyond the thesis (issue 19, docs/extensions.md): ext-rough-bump-lqr over a rough
# field instead of one bump: six Gaussian bumps (assumed, hand-placed so that both
# wheels meet some, one of them both at once) along the straight line y = 1.25 m of the
# axle centre, heights 0.15-0.4 m. Same LQR, same nominal (flat-ground steady roll:
# the field is a disturbance), same start; everything else as ext-rough-bump-lqr (whose
# comments give the reasons). The open-loop counterpart is ext-rough-field-open.
name: ext-rough-field-lqr
description: Rough-terrain vehicle over a field of six Gaussian bumps under LQR (beyond the thesis)
model:
  name: rough_terrain_vehicle
  params: {m_d: 4.0, m_1: 0.5, m_2: 0.5, r_ini: 0.75, r_d: 0.4, k: 250.0, mu: 12.0, g: 9.81,
           l: 2.5, traction_sign: 1.0}
formulation: {method: lambda_dot, alpha: 12.0, beta: 12.0, gamma: 12.0}
terrain:   # assumed (see above)
  type: sum
  terms:
    - {type: gaussian, center: [10.0, 0.0], amplitude: 0.3, sigma: [1.0, 0.8]}
    - {type: gaussian, center: [16.0, 2.5], amplitude: 0.4, sigma: [1.2, 0.8]}
    - {type: gaussian, center: [22.0, 1.25], amplitude: 0.25, sigma: [1.5, 2.0]}
    - {type: gaussian, center: [28.0, -0.2], amplitude: 0.2, sigma: [0.8, 0.8]}
    - {type: gaussian, center: [33.0, 2.8], amplitude: 0.35, sigma: [1.0, 1.0]}
    - {type: gaussian, center: [40.0, 0.3], amplitude: 0.15, sigma: [2.0, 1.0]}
initial:
  q: {x1: 0.0, y1: 0.0, x2: 0.0, y2: 2.5, theta: 0.0, r1: 0.672018, r2: 0.672018}   # assumed: on the nominal
  qdot: {x1: 2.6, x2: 2.6, phi: 3.868941}                                        # assumed: at speed
controller:
  type: lqr
  flavour: constant
  feedforward: false
  reference: {type: line, start: [0.0, 1.25], heading: 0.0, speed: 2.6}   # axle centre; speed assumed
  # assumed: d weighted so that |d| stays on the half axle (1.25 m): max 1.18 m on the bump
  Q: {y1: 100.0, y2: 100.0, theta: 100.0, x1: 10.0, x2: 10.0, d: 1000.0, default: 1.0}
  R: {default: 0.01}                                                                  # assumed
  exclude: [lambda_1, lambda_2, lambda_3, lambda_4, lambda_5, lambda_6, lambda_7, lambda_8,
            phi, alpha, alpha_dot]
  gain_dt: 0.5            # assumed: a straight line, one gain
horizon: {t_end: 30.0, dt: 0.02}   # assumed: 22 s past the bump (the thesis: 50 s from rest)
solver: {method: cvodes_bdf, rtol: 1.0e-8, atol: 1.0e-10}
