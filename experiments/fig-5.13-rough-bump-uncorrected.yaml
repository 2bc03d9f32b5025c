# Thesis Fig. 5.13, natural response: the rough-terrain vehicle (Section 5.2) drives
# straight for 50 s over a Gaussian bump centred at (15, 0), amplitude 0.8 m, that
# only wheel 1 (right) crosses; wheel 2 (left, 2.5 m away) stays on even ground
# (the bump is < 6 mm high there). The disk spins at a constant rate and stays
# centred: the PD laws 5.43 with d_d = 0 (bump_correction with enabled: false is
# exactly that law; the corrected run extends this spec).
# Parameters as table-5.3-rough-rest.yaml (k = 250 N/m changed, l = 2.5 m assumed).
# ASSUMED (the thesis gives none): bump widths sigma = [1.0, 0.8] m (1 m along the
# path as in 4.33; 0.8 m across so that the other wheel stays on even ground);
# alpha_d = -20 t rad/s, i.e. about 2.6 m/s: the vehicle climbs the bump on its kinetic
# energy (the spinning disk only exchanges momentum with the body), and below
# alpha_dot ~ -17 rad/s it barely makes it over (phi_dot drops to ~0.5 rad/s at the top).
name: fig-5.13-rough-bump-uncorrected
figure: "5.13"
description: Rough-terrain vehicle over a bump under wheel 1, disk centred (thesis Fig. 5.13)
model:
  name: rough_terrain_vehicle
  params: {m_d: 4.0, m_1: 0.5, m_2: 0.5, r_ini: 0.75, r_d: 0.4, k: 250.0, mu: 12.0, g: 9.81,
           l: 2.5, traction_sign: 1.0}
formulation: {method: lambda_dot, alpha: 12.0, beta: 12.0, gamma: 12.0}
terrain: {type: gaussian, center: [15.0, 0.0], amplitude: 0.8, sigma: [1.0, 0.8]}   # thesis: centre, amplitude
initial:
  q: {x1: 0.0, y1: 0.0, x2: 0.0, y2: 2.5, theta: 0.0}   # wheel 1 heads for the bump centre
controller:
  type: bump_correction
  enabled: false              # c = 0: d_d = 0
  alpha_rate: -20.0           # assumed (see above)
  gains: {kp_alpha: 100.0, kd_alpha: 10.0, ff_alpha: 1.0, kp_d: 10000.0, kd_d: 100.0, ff_d: 1.0}  # Table 5.3, 5.43
horizon: {t_end: 50.0, dt: 0.02}   # thesis: 50 s
solver: {method: cvodes_bdf, rtol: 1.0e-8, atol: 1.0e-10}
