# Thesis Figs. 5.6-5.7 and Table 5.2, corrected simulation: the same Dubins path,
# but the schedule uses the speeds the model actually reaches, measured at build
# time by a short simulation of the model (spin-up on a straight line, then a steady
# turn at d_turn): the straight speed, the spin-up lag and the higher speed in a
# turn. The thesis lowered the arc times to 22.1323 s; here they follow from the
# measured turn speed (nothing typed in).
name: fig-5.6-sfeir-dubins-corrected
figure: "5.6"
description: Sfeir vehicle on a Dubins schedule with the measured turn speed (thesis 5.1.2)
extends: fig-5.6-sfeir-dubins-uncorrected.yaml
controller:
  correction: corrected
  probe: {t_straight: 15.0, t_turn: 25.0, dt: 0.05}   # assumed probe lengths (settled speed checked)
