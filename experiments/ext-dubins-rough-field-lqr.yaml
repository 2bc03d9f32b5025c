# Beyond the thesis (issue 19, docs/extensions.md): ext-dubins-rough-flat over rough
# ground: five Gaussian bumps (0.15-0.2 m high) placed along the Dubins path, each under
# one wheel (1.25 m off the path, alternately right and left, at arc lengths 6, 14, 22,
# 30, 38 m). The nominal stays the flat-ground steady roll / turn (the relief is a
# disturbance); everything else as ext-dubins-rough-flat, whose comments give the reasons.
name: ext-dubins-rough-field-lqr
description: Rough-terrain vehicle, LQR along the Dubins path (0,0,0) -> (30,30,0) over five bumps (beyond the thesis)
model:
  name: rough_terrain_vehicle
  params: {m_d: 4.0, m_1: 0.5, m_2: 0.5, r_ini: 0.75, r_d: 0.4, k: 250.0, mu: 12.0, g: 9.81,
           l: 2.5, traction_sign: 1.0}
formulation: {method: lambda_dot, alpha: 12.0, beta: 12.0, gamma: 12.0}
terrain:   # assumed: five bumps along the path, each under one wheel (alternately right, left)
  type: sum
  terms:
    - {type: gaussian, center: [6.33, 0.03], amplitude: 0.2, sigma: [1.0, 0.8]}
    - {type: gaussian, center: [11.05, 6.82], amplitude: 0.15, sigma: [1.0, 0.8]}
    - {type: gaussian, center: [16.16, 13.31], amplitude: 0.2, sigma: [1.0, 0.8]}
    - {type: gaussian, center: [15.22, 21.76], amplitude: 0.15, sigma: [1.0, 0.8]}
    - {type: gaussian, center: [22.14, 26.28], amplitude: 0.2, sigma: [1.0, 0.8]}
initial:   # assumed: on the nominal (steady roll at 1.3 m/s: r = 0.657044 m)
  q: {x1: -2.6, y1: -1.25, x2: -2.6, y2: 1.25, theta: 0.0, r1: 0.657044, r2: 0.657044}
  qdot: {x1: 1.3, x2: 1.3, phi: 1.978558}
controller:
  type: lqr
  flavour: frozen
  reference: {type: dubins, start: [0.0, 0.0, 0.0], goal: [30.0, 30.0, 0.0], radius: 15.0,
              speed: 1.3, hold: 2.0, blend: 2.0}   # assumed (see above)
  Q: {y1: 100.0, y2: 100.0, theta: 100.0, x1: 10.0, x2: 10.0, d: 1000.0, default: 1.0}   # assumed
  R: {default: 0.01}                                                                  # assumed
  exclude: [lambda_1, lambda_2, lambda_3, lambda_4, lambda_5, lambda_6, lambda_7, lambda_8,
            phi, alpha, alpha_dot]
  # assumed: gains and nominal every 0.25 s, interpolated by cubic B-splines. Linear
  # tables put a kink into u(t) at every knot, which CVODES resolves with ~40 small steps
  # each (measured on this file: 20,463 steps, 35.5 s with linear tables every 0.1 s;
  # 5,149 steps, 3.5 s with these; endpoint error 0.02424 -> 0.02419 m)
  gain_dt: 0.25
  interpolation: bspline
horizon: {t_end: 41.0, dt: 0.05}   # assumed: 2.75 s past the arrival
solver: {method: cvodes_bdf, rtol: 1.0e-8, atol: 1.0e-10}
