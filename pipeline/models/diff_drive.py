"""Differential-drive robot with contact-point coordinates (thesis 3.50–3.55).

q = (x1, y1, x2, y2, θ, φ1, φ2): the two contact points, the heading and the
wheel angles. T = ½ m_c (ẋ1² + ẏ1² + ẋ2² + ẏ2²) + ½ J_θ θ̇² + ½ J_w (φ̇1² + φ̇2²)
with the thesis' unit values (3.51: m_c = 1, J_θ = 2/3, J_w = 1/2, wheel radius
and axle length 1). Three nonholonomic constraints (3.52: one lateral no-skid
for the centre, one no-slip per wheel) and two holonomic rigidity constraints
(3.53). Inputs: wheel torques τ_φ1, τ_φ2.

Departure from the printed text (docs/errata.md): NC1 of 3.52 is printed
½(ẋ1 + ẋ2) sin θ + ½(ẏ1 + ẏ2) cos θ; with the forward direction (cos θ, sin θ)
used by NC2/NC3 the lateral direction is (−sin θ, cos θ), so the no-skid
constraint is −½(ẋ1 + ẋ2) sin θ + ½(ẏ1 + ẏ2) cos θ = 0 (the printed sign makes
the vehicle slide sideways except along the diagonals).
With 3.53 the vector from contact 2 to contact 1 is (sin θ, −cos θ): wheel 1 is
on the right, so φ̇1 = v + (axle/2) θ̇ in a left turn.
"""

from __future__ import annotations

import sys

import casadi as ca
import numpy as np

from dde.mechanics.system import MechanicalSystem, SystemBuilder
from dde.models.registry import ModelEntry, register


def build(terrain=None) -> MechanicalSystem:
    b = SystemBuilder("diff_drive", __doc__.splitlines()[0], "3.50–3.53")
    x1, y1, x2, y2 = (b.coordinate(c, "m") for c in ("x1", "y1", "x2", "y2"))
    th = b.coordinate("theta", "rad", "heading")
    b.coordinate("phi1", "rad", "right wheel angle")
    b.coordinate("phi2", "rad", "left wheel angle")
    mc = b.parameter("m_c", 1.0, "kg", "mass at each contact point", "thesis 3.51", positive=True)
    J = b.parameter("J_theta", 2.0 / 3.0, "kg·m^2", "yaw inertia (½ J = 4/12)", "thesis 3.51",
                    positive=True)
    Jw = b.parameter("J_w", 0.5, "kg·m^2", "wheel spin inertia (½ J = 1/4)", "thesis 3.51",
                     positive=True)
    r = b.parameter("r", 1.0, "m", "wheel radius", "thesis 3.2 (unit radius)", positive=True)
    a = b.parameter("axle", 1.0, "m", "axle length", "thesis 3.2 (unit axle)", positive=True)
    v = {c: b.velocity(c) for c in ("x1", "y1", "x2", "y2", "theta", "phi1", "phi2")}
    b.point_mass(mc, ca.vertcat(x1, y1), label="contact_1")
    b.point_mass(mc, ca.vertcat(x2, y2), label="contact_2")
    b.kinetic(0.5 * J * v["theta"] ** 2 + 0.5 * Jw * (v["phi1"] ** 2 + v["phi2"] ** 2))
    c, s = ca.cos(th), ca.sin(th)
    b.nonholonomic("no_skid", -0.5 * (v["x1"] + v["x2"]) * s + 0.5 * (v["y1"] + v["y2"]) * c,
                   "lateral no-skid of the centre (3.52, sign erratum)")
    b.nonholonomic("no_slip_1", v["x1"] * c + v["y1"] * s - r * v["phi1"], "wheel 1 (3.52)")
    b.nonholonomic("no_slip_2", v["x2"] * c + v["y2"] * s - r * v["phi2"], "wheel 2 (3.52)")
    b.holonomic("rigid_x", x1 - x2 - a * s, "axle rigidity (3.53)")
    b.holonomic("rigid_y", y1 - y2 + a * c, "axle rigidity (3.53)")
    b.input("phi1")
    b.input("phi2")
    return b.build()


def nominal_coordinates(ref, params: dict) -> tuple[dict, dict, dict]:
    """q, q̇, q̈ along a planar reference (3.54–3.55): θ from the path tangent,
    contact points from the rigidity constraints, wheel rates from NC2/NC3."""
    a, r = params["axle"], params["r"]
    th, thd, thdd = ref.psi, ref.psid, ref.psidd
    s, c = np.sin(th), np.cos(th)
    h = 0.5 * a
    q = {"x1": ref.x + h * s, "y1": ref.y - h * c, "x2": ref.x - h * s, "y2": ref.y + h * c,
         "theta": th}
    qd = {"x1": ref.xd + h * c * thd, "y1": ref.yd + h * s * thd,
          "x2": ref.xd - h * c * thd, "y2": ref.yd - h * s * thd, "theta": thd}
    qdd = {"x1": ref.xdd + h * (c * thdd - s * thd**2), "y1": ref.ydd + h * (s * thdd + c * thd**2),
           "x2": ref.xdd - h * (c * thdd - s * thd**2), "y2": ref.ydd - h * (s * thdd + c * thd**2),
           "theta": thdd}
    for w, sign in (("phi1", 1.0), ("phi2", -1.0)):
        rate = (ref.v + sign * h * thd) / r
        acc = (ref.vd + sign * h * thdd) / r
        qd[w], qdd[w] = rate, acc
        q[w] = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(ref.t))])
    return q, qd, qdd


def scene(traj, params, terrain=None):
    from dde.models.scene import Ring, Scene, Segments

    r = params["r"]
    x1, y1, x2, y2, th = (traj.column(c) for c in ("x1", "y1", "x2", "y2", "theta"))
    axis = np.stack([-np.sin(th), np.cos(th), np.zeros_like(th)], axis=1)
    w1 = np.stack([x1, y1, np.full_like(x1, r)], axis=1)
    w2 = np.stack([x2, y2, np.full_like(x2, r)], axis=1)
    ref = None
    if "x_desired" in traj.reference:
        ref = np.stack([traj.reference["x_desired"], traj.reference["y_desired"],
                        np.zeros_like(traj.t)], axis=1)
    return Scene(
        t=traj.t,
        rings=[Ring("robot/wheel_1", w1, axis, np.full_like(x1, r), traj.column("phi1")),
               Ring("robot/wheel_2", w2, axis, np.full_like(x2, r), traj.column("phi2"))],
        segments=[Segments("robot/axle", np.stack([w1, w2], axis=1)[:, None, :, :])],
        actual_path=np.stack([(x1 + x2) / 2, (y1 + y2) / 2, np.zeros_like(x1)], axis=1),
        reference_path=ref,
    )


def metrics(traj, params) -> dict:
    """Against the reference point due at the same time (the axle centre's position error
    e = p − p_d(t)): ``max_lateral_error``, the largest |component of e normal to the
    reference heading| (not the distance to the path: docs/output-format.md),
    ``rms_position_error``, the RMS of |e| over the output samples, and
    ``control_effort`` = ∫ |u|² dt."""
    out = {}
    if "x_desired" in traj.reference:
        xc = 0.5 * (traj.column("x1") + traj.column("x2"))
        yc = 0.5 * (traj.column("y1") + traj.column("y2"))
        ex, ey = xc - traj.reference["x_desired"], yc - traj.reference["y_desired"]
        psi = traj.reference["theta_desired"]
        cross = -ex * np.sin(psi) + ey * np.cos(psi)
        out["max_lateral_error"] = float(np.max(np.abs(cross)))
        out["rms_position_error"] = float(np.sqrt(np.mean(ex**2 + ey**2)))
        # ∫ |u|² dt: the integrator's quadratures (docs/output-format.md, "Integrals")
        out["control_effort"] = float(sum(traj.integral(f"effort_{n}", traj.inputs[:, j] ** 2)
                                          for j, n in enumerate(traj.input_names)))
    return out


ENTRY = register(
    ModelEntry(
        name="diff_drive",
        build=build,
        description="differential drive with contact-point coordinates, 3 nonholonomic + 2 "
        "holonomic constraints",
        equations="3.50–3.55",
        default_formulation="lambda_dot",
        default_gains={"alpha": 5.0, "beta": 5.0, "gamma": 5.0},
        scene=scene,
        metrics=metrics,
        nominal_coordinates=nominal_coordinates,
        module=sys.modules[__name__],
    )
)
