# Thesis Figs. 5.4-5.5: the control law 5.18 with the thesis' own (uncorrected)
# schedule of Section 5.1.2, written with the generic `pd` controller and a
# `schedule` set-point for d: centre for 50 s, left for T_c1 = 30.4607 s, centre
# for T_l = 120.1513 s, right for T_c2 = 30.4607 s, centre to the end (250 s).
# Gains of Table 5.1: kp_alpha = 5, kd_alpha = 1 (with the alpha_dd_d feedforward
# of 5.18), kp_d = 10000 (a pure P law, no damping, no feedforward).
# ASSUMED (the thesis gives none): the spin rate alpha_d = -3.21892 t rad/s
# (negative: the body counter-rotates, phi_dot = -0.130 alpha_dot, and rolls
# forward) and the offset +-0.525552 m on the arcs. They are the numbers for which
# the planner (`sfeir_dubins`, uncorrected) produces exactly these durations from
# (0, 0, 0) to (10, 10, 0): V = 0.06983 m/s, turning radius 1.7991 m (see
# fig-5.6-sfeir-dubins-uncorrected.yaml). Smooth tanh steps 1 s wide (assumed).
name: fig-5.4-sfeir-thesis-schedule
figure: "5.4"
description: Sfeir vehicle, law 5.18 with the thesis' printed Dubins schedule (Figs. 5.4-5.5)
extends: sfeir/_base.yaml
controller:
  type: pd
  laws:
    tau_alpha:
      coordinate: alpha
      kp: 5.0           # Table 5.1
      kd: 1.0           # Table 5.1
      feedforward: 1.0  # 5.18: + alpha_dd_d
      desired: {type: ramp, slope: -3.21892}   # assumed spin rate
    tau_d:
      coordinate: d
      kp: 10000.0       # Table 5.1
      kd: 0.0           # 5.18: P only
      feedforward: 0.0
      desired:
        type: schedule
        initial: 0.0
        #       50 s      + T_c1     + T_l       + T_c2     (thesis 5.1.2)
        times: [50.0, 80.4607, 200.612, 231.0727]
        values: [0.525552, 0.0, -0.525552, 0.0]   # assumed offset magnitude
        transition: 1.0                         # assumed
