# Thesis Figs. 5.6-5.7 and Table 5.2, first simulation: the Dubins schedule planned
# with the speed predicted from alpha_dot alone (momentum balance of the straight
# roll: V = r phi_dot, phi_dot = -0.130 alpha_dot), as the thesis first did.
# Start pose (0, 0, 0) (assumed, initial.q of the base spec), goal (10, 10, 0)
# (implied by Table 5.2), 50 s with the disk centred first (thesis 5.1.2).
# ASSUMED spin rate and offset, chosen so that this plan reproduces the thesis'
# durations: with them the planner computes T_c1 = T_c2 = 30.4607 s and
# T_l = 120.1513 s (word LSR, turning radius 1.7991 m from the static tilt at
# d = 0.5256 m). They were found with
# dde.controllers.sfeir_dubins.fit_to_durations (tests check it).
# Gains of Table 5.1; smooth steps 1 s wide (assumed).
name: fig-5.6-sfeir-dubins-uncorrected
figure: "5.6"
description: Sfeir vehicle on a Dubins schedule planned with the alpha_dot-only speed (thesis 5.1.2)
extends: sfeir/_base.yaml
controller:
  type: sfeir_dubins
  goal: [10.0, 10.0, 0.0]       # implied by Table 5.2
  alpha_rate: -3.21892          # assumed (see above)
  d_turn: 0.525552              # assumed (see above)
  t_hold: 50.0                  # thesis 5.1.2
  correction: uncorrected
  gains: {kp_alpha: 5.0, kd_alpha: 1.0, ff_alpha: 1.0, kp_d: 10000.0, kd_d: 0.0}  # Table 5.1, 5.18
  transition: 1.0               # assumed
