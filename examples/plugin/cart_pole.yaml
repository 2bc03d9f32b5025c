# Example spec for the cart_pole_py plugin model (examples/plugin, not a thesis figure).
# The thesis has no cart-pole, so every number below is assumed:
#   m_cart = 1 kg, m_pole = 0.1 kg, l = 1 m, g = 9.81 m/s^2 (standard gravity),
#   mu = 0.1 N s/m (light rail friction), theta(0) = 0.2 rad, zero cart force.
# Install the plugin first: pip install examples/plugin  (see examples/plugin/README.md)
name: cart-pole-swing
description: cart-pole released from a small pole angle, no cart force (example plugin)
model:
  name: cart_pole_py
  params: {m_cart: 1.0, m_pole: 0.1, l: 1.0, g: 9.81, mu: 0.1}   # all assumed
formulation:
  method: differentiated   # no constraints: every formulation reduces to M q'' = f
initial:
  q: {x: 0.0, theta: 0.2}  # assumed: a small swing about the hanging equilibrium
  qdot: {x: 0.0, theta: 0.0}
controller:
  type: constant
  inputs: {tau_x: 0.0}     # assumed: free swing, no force on the cart
horizon: {t_end: 5.0, dt: 0.01}
solver: {method: cvodes_bdf, rtol: 1.0e-10, atol: 1.0e-12}   # assumed: tight, for the energy check
