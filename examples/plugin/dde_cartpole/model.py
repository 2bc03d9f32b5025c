"""Cart-pole: a cart on a horizontal rail carrying a freely hinged uniform pole.

q = (x, θ): cart position on the rail and pole angle from the downward vertical
(θ = 0 hangs down, θ = π is upright), rotation positive from −z towards +x.
With the pole's centre of mass at (x + ½ l sin θ, −½ l cos θ) and its inertia
about the centre l² m_p / 12:

    T = ½ (m_c + m_p) ẋ² + ½ m_p l ẋ θ̇ cos θ + ⅙ m_p l² θ̇²
    U = −½ m_p g l cos θ
    D = ½ μ ẋ²                       (viscous damping of the cart on the rail)

One generalized input, the horizontal force τ_x on the cart. The system is
declared in minimal coordinates, so it has no constraints. With τ_x = 0 and
μ = 0 the energy T + U and the horizontal momentum p_x = ∂T/∂ẋ
= (m_c + m_p) ẋ + ½ m_p l θ̇ cos θ are conserved (x is cyclic).

An example plugin, not a thesis model: every parameter value is assumed. Registered as
``cart_pole_py``: dde ships the same system as a model file, ``cart_pole``
(pipeline/models/files/cart_pole.yaml, docs/models-in-yaml.md); this package shows the
Python way.
"""

from __future__ import annotations

import sys

import casadi as ca
import numpy as np

from dde.mechanics.system import MechanicalSystem, SystemBuilder
from dde.models.registry import ModelEntry

CART_WIDTH, CART_HEIGHT = 0.4, 0.2  # drawing only, m


def build(terrain=None) -> MechanicalSystem:
    """The cart-pole Lagrangian on a :class:`SystemBuilder` (no hand-derived equations)."""
    b = SystemBuilder("cart_pole_py", __doc__.splitlines()[0], "-")
    x = b.coordinate("x", "m", "cart position on the rail")
    th = b.coordinate("theta", "rad", "pole angle from the downward vertical")
    mc = b.parameter("m_cart", 1.0, "kg", "cart mass", "assumed: example plugin", positive=True)
    mp = b.parameter("m_pole", 0.1, "kg", "pole mass (uniform rod)", "assumed: example plugin",
                     positive=True)
    length = b.parameter("l", 1.0, "m", "pole length", "assumed: example plugin", positive=True)
    g = b.parameter("g", 9.81, "m/s^2", "gravity", "assumed: standard gravity", positive=True)
    mu = b.parameter("mu", 0.1, "N·s/m", "viscous damping of the cart", "assumed: example plugin")
    b.point_mass(mc, ca.vertcat(x, 0), label="cart")
    b.point_mass(mp, ca.vertcat(x + 0.5 * length * ca.sin(th), -0.5 * length * ca.cos(th)),
                 label="pole_centre")
    b.kinetic(0.5 * (mp * length**2 / 12) * b.velocity("theta") ** 2)  # rod about its centre
    b.point("pole_tip", ca.vertcat(x + length * ca.sin(th), -length * ca.cos(th)))
    b.potential(-0.5 * mp * g * length * ca.cos(th))
    b.dissipation(0.5 * mu * b.velocity("x") ** 2)
    b.input("x")
    return b.build()


def initial(params: dict) -> dict:
    """Default initial coordinates: the cart at the origin, the pole hanging at rest
    (the stable equilibrium θ = 0); a spec's ``initial.q`` overrides them."""
    return {"x": 0.0, "theta": 0.0}


def momentum_x(traj, params: dict) -> np.ndarray:
    """Horizontal momentum p_x = (m_c + m_p) ẋ + ½ m_p l θ̇ cos θ along ``traj``."""
    mc, mp, length = params["m_cart"], params["m_pole"], params["l"]
    return ((mc + mp) * traj.column("x_dot")
            + 0.5 * mp * length * traj.column("theta_dot") * np.cos(traj.column("theta")))


def scene(traj, params, terrain=None):
    """Rail, cart outline and pole in the x–z plane (y = 0)."""
    from dde.models.scene import Points, Scene, Segments

    x, th, length = traj.column("x"), traj.column("theta"), params["l"]
    n = len(x)
    zero = np.zeros(n)
    pivot = np.stack([x, zero, zero], axis=1)
    tip = np.stack([x + length * np.sin(th), zero, -length * np.cos(th)], axis=1)
    w, h = 0.5 * CART_WIDTH, 0.5 * CART_HEIGHT
    corners = np.array([[-w, 0, -h], [w, 0, -h], [w, 0, h], [-w, 0, h]])
    box = pivot[:, None, :] + corners[None, :, :]  # (n, 4, 3)
    cart = np.stack([box, np.roll(box, -1, axis=1)], axis=2)  # (n, 4, 2, 3): the 4 edges
    pole = np.stack([pivot, tip], axis=1)[:, None, :, :]  # (n, 1, 2, 3)
    span = max(1.0, float(np.max(np.abs(x))) + length)
    rail = np.broadcast_to(np.array([[[-span, 0, -h], [span, 0, -h]]]), (n, 1, 2, 3))
    return Scene(
        t=traj.t,
        segments=[Segments("world/rail", rail), Segments("world/robot/cart", cart),
                  Segments("world/robot/pole", pole)],
        points=[Points("world/robot/pivot", pivot[:, None, :], 0.03),
                Points("world/robot/pole_tip", tip[:, None, :], 0.04)],
        actual_path=tip,
    )


def metrics(traj, params) -> dict:
    """Summary columns: the largest pole angle and the drift of p_x (zero when τ_x = μ = 0)."""
    px = momentum_x(traj, params)
    return {"theta_max": float(np.max(np.abs(traj.column("theta")))),
            "momentum_x_drift": float(np.max(np.abs(px - px[0])))}


# Not passed to dde.models.register: dde registers this object itself, under the
# entry point's name (``cart_pole_py`` in pyproject.toml), which must equal ``name``.
ENTRY = ModelEntry(
    name="cart_pole_py",
    build=build,
    description="cart-pole (example plugin): cart on a rail, hinged uniform pole, unconstrained",
    equations="-",  # not a thesis model (dde list models prints "thesis -")
    default_formulation="differentiated",
    scene=scene,
    initial=initial,
    metrics=metrics,
    module=sys.modules[__name__],
)
