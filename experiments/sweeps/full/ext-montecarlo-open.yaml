# Beyond the thesis (issue 19 part 3, docs/extensions.md "Monte Carlo"): the full
# Monte-Carlo study, open loop: the thesis' Dubins schedule (rough_dubins, as
# ext-dubins-rough-field-open / fig-5.11-rough-dubins-flat, whose comments give the
# reasons for its values) to the same 100 random goals over the same 3 random fields as
# ext-montecarlo-lqr.yaml (the goal draws are the same columns of the same seeded
# generator). The schedule plans with the turning radius its d_turn = 1 m reaches
# (about 12.5 m, measured by its probe runs), not the closed loop's drawn radius: the
# thesis' method as it is. It starts at rest at the origin.
#
#   dde sweep experiments/sweeps/full/ext-montecarlo-open.yaml --jobs 2
#
# Assumed (beyond the thesis): as ext-montecarlo-lqr.yaml; horizon 130 s (the schedule
# starts from rest and holds 3 s; the longest plan arrives before 125 s).
name: ext-montecarlo-open-point
figure: null
description: one point of the open-loop Monte-Carlo study (the thesis' Dubins schedule over a random rough field; beyond the thesis)
model:
  name: rough_terrain_vehicle
  params: {m_d: 4.0, m_1: 0.5, m_2: 0.5, r_ini: 0.75, r_d: 0.4, k: 250.0, mu: 12.0, g: 9.81,
           l: 2.5, traction_sign: 1.0}
formulation: {method: lambda_dot, alpha: 12.0, beta: 12.0, gamma: 12.0}
terrain: {type: random_bumps, seed: 1, count: 40, x: [-40.0, 40.0], y: [-40.0, 40.0],
          amplitude: [0.05, 0.2], sigma: [0.8, 1.5]}
initial:
  q: {x1: 0.0, y1: -1.25, x2: 0.0, y2: 1.25, theta: 0.0}   # axle centre at the origin, at rest
controller:   # as ext-dubins-rough-field-open
  type: rough_dubins
  goal: [30.0, 30.0, 0.0]     # drawn by the sweep
  alpha_rate: -10.0           # assumed
  d_turn: 1.0                 # assumed
  t_hold: 3.0                 # assumed
  gains: {kp_alpha: 100.0, kd_alpha: 10.0, ff_alpha: 1.0, kp_d: 10000.0, kd_d: 100.0, ff_d: 1.0}  # Table 5.3, 5.43
  transition: 1.0
  probe: {t_straight: 10.0, t_turn: 20.0, dt: 0.05}
  probe_ground: flat          # assumed: calibrate the speeds and radius on the relief levelled (the thesis probes flat ground; on a random field the turn speed never settles)
solver: {method: cvodes_bdf, rtol: 1.0e-8, atol: 1.0e-10}
horizon: {t_end: 130.0, dt: 0.05}
outputs: {rerun: false}
sweep:
  name: ext-montecarlo-open-full
  method: monte_carlo
  count: 100
  seed: 19
  parameters:
    controller.goal[0]: [-21.0, 21.0]         # m, uniform (same draws as the closed loop)
    controller.goal[1]: [-21.0, 21.0]         # m, uniform
    controller.goal[2]: [-3.14159, 3.14159]   # rad, uniform
  grid:
    terrain.seed: [1, 2, 3]
