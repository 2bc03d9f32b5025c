# Thesis Table 5.1 regenerated from this run's parameters, and the rest state the
# thesis does not discuss: the vehicle released with uncompressed wheels (r = r_i),
# the disk centred and held by the P law on d (kp_d = 10000, Table 5.1) and not
# spinning (alpha_d = 0, kp_alpha = 5, kd_alpha = 1). The wheels settle at
# r_i - (m_b + m_d) g / 2k = 0.1666 m: compressed by a third.
name: table-5.1-sfeir-rest
figure: "Table 5.1"
description: Sfeir vehicle at rest, disk centred and controlled; Table 5.1 parameters
extends: sfeir/_base.yaml
initial:
  q: {r: 0.25}   # released uncompressed (assumed)
controller:
  type: pd
  laws:
    tau_alpha: {coordinate: alpha, kp: 5.0, kd: 1.0, feedforward: 1.0, desired: 0.0}
    tau_d: {coordinate: d, kp: 10000.0, kd: 0.0, feedforward: 0.0, desired: 0.0}
horizon: {t_end: 30.0, dt: 0.01}   # assumed: the dampers settle r in ~10 s
