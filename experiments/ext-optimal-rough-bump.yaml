name: ext-optimal-rough-bump
figure: "ext-5.13"
description: Optimal disk offset d_d(t) keeping the heading over the Fig. 5.13 bump (dde optimize)
model:
  name: rough_terrain_vehicle
  params: {m_d: 4.0, m_1: 0.5, m_2: 0.5, r_ini: 0.75, r_d: 0.4, k: 250.0, mu: 12.0, g: 9.81,
           l: 2.5, traction_sign: 1.0}
formulation: {method: lambda_dot, alpha: 12.0, beta: 12.0, gamma: 12.0}
terrain: {type: gaussian, center: [15.0, 0.0], amplitude: 0.8, sigma: [1.0, 0.8]}
initial:
  q: {x1: 0.0, y1: 0.0, x2: 0.0, y2: 2.5, theta: 0.0}
controller:
  type: pd
  laws:
    tau_alpha: {coordinate: alpha, kp: 100.0, kd: 10.0, feedforward: 1.0,
                desired: {type: ramp, slope: -20.0}}
    tau_d: {coordinate: d, kp: 10000.0, kd: 100.0, feedforward: 1.0, desired: 0.0}
horizon: {t_end: 50.0, dt: 0.02}
solver: {method: cvodes_bdf, rtol: 1.0e-8, atol: 1.0e-10}
optimize:
  scheme: radau
  degree: 3
  window: {start: 3.0, end: 12.0}
  mesh: [[0.6667, 120], [1.0, 15]]
  inputs:
    d_desired: {shape: polynomial, degree: 1, continuous: true, lower: -1.0, upper: 1.0}
  objective:
    effort: {tau_d: 1.0e-4}
  terminal: {theta: 0.0, theta_dot: 0.0, d: 0.0, d_dot: 0.0}
  guess: controller
  ipopt: {max_iter: 300, tol: 1.0e-8, mumps_scaling: 0, mumps_permuting_scaling: 0,
          hessian_approximation: limited-memory}
