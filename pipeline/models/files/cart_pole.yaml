# Cart-pole: a cart on a horizontal rail carrying a freely hinged uniform pole.
# Not a thesis model: every parameter value is assumed. The quick example of
# docs/models-in-yaml.md; examples/plugin/ declares the same system in Python.
#
# q = (x, θ): cart position on the rail and pole angle from the downward vertical
# (θ = 0 hangs down, θ = π is upright), rotation positive from −z towards +x.
# The pole's centre of mass is at (x + ½ l sin θ, −½ l cos θ), its inertia about the
# centre l² m_p / 12:
#   T = ½ (m_c + m_p) ẋ² + ½ m_p l ẋ θ̇ cos θ + ⅙ m_p l² θ̇²
#   U = −½ m_p g l cos θ,   D = ½ μ ẋ²  (viscous damping of the cart on the rail)
# One input, the horizontal force tau_x on the cart; no constraints (minimal coordinates).
# With tau_x = 0 and μ = 0, T + U and p_x = ∂T/∂ẋ are conserved (x is cyclic).
name: cart_pole
description: "cart-pole: cart on a rail, hinged uniform pole, unconstrained"
equations: "-"

coordinates:
  x: {unit: m, meaning: cart position on the rail}
  theta: {unit: rad, meaning: pole angle from the downward vertical}

parameters:
  m_cart: {default: 1.0, unit: kg, meaning: cart mass, source: "assumed: example model", positive: true}
  m_pole: {default: 0.1, unit: kg, meaning: pole mass (uniform rod), source: "assumed: example model", positive: true}
  l: {default: 1.0, unit: m, meaning: pole length, source: "assumed: example model", positive: true}
  g: {default: 9.81, unit: m/s^2, meaning: gravity, source: "assumed: standard gravity", positive: true}
  mu: {default: 0.1, unit: N·s/m, meaning: viscous damping of the cart, source: "assumed: example model"}

points:
  pivot: "[x, 0]"
  pole_tip: "[x + l*sin(theta), -l*cos(theta)]"

masses:
  cart: {mass: m_cart, position: "[x, 0]"}
  pole_centre: {mass: m_pole, position: "[x + 0.5*l*sin(theta), -0.5*l*cos(theta)]"}

kinetic: 0.5*(m_pole*l^2/12)*theta_dot^2     # the rod's rotation about its centre
potential: -0.5*m_pole*g*l*cos(theta)
dissipation: 0.5*mu*x_dot^2

inputs:
  tau_x: {coordinate: x, meaning: horizontal force on the cart}

initial:           # the cart at the origin, the pole hanging at rest
  x: 0
  theta: 0

formulation: {method: differentiated}   # no constraints: every formulation is M q̈ = f

scene:
  plane: xz
  segments:
    pole: {from: pivot, to: pole_tip}
    cart_top: {from: "[x - 0.2, 0.1]", to: "[x + 0.2, 0.1]"}
    cart_bottom: {from: "[x - 0.2, -0.1]", to: "[x + 0.2, -0.1]"}
    cart_left: {from: "[x - 0.2, -0.1]", to: "[x - 0.2, 0.1]"}
    cart_right: {from: "[x + 0.2, -0.1]", to: "[x + 0.2, 0.1]"}
  spheres:
    pivot: {at: pivot, radius: 0.03}
    pole_tip: {at: pole_tip, radius: 0.04}
  path: pole_tip

metrics:
  theta_max: {expression: theta, reduce: max_abs}
  momentum_x_drift:   # |p_x(t) − p_x(0)|, zero when tau_x = mu = 0
    expression: (m_cart + m_pole)*x_dot + 0.5*m_pole*l*theta_dot*cos(theta)
    reduce: drift
