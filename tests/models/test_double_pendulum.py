"""The double pendulum model file (pipeline/models/files/double_pendulum.yaml): two
holonomic rods in Cartesian coordinates, joint torques by their virtual power.

Physics, not code: T + U conserved undamped, rod residuals bounded under lambda_dot, the
small-angle frequencies of its linearization equal to the closed-form normal modes, and
the Cartesian model with B(q) derived from the virtual power moves as the same pendulum
in joint angles (two coordinates, no constraint, B constant).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from dde.cli.model import linearization
from dde.mechanics import SystemBuilder, derive
from dde.run.assemble import build
from dde.simulate import simulate
from tests.helpers import spec

TIGHT = {"rtol": 1e-10, "atol": 1e-12, "compile": "never"}


def cartesian(a1: float, a2: float, l1: float = 1.0, l2: float = 1.0) -> dict:
    """(x1, y1, x2, y2) of the rods at angles a1, a2 from the downward vertical."""
    x1, y1 = l1 * math.sin(a1), -l1 * math.cos(a1)
    return {"x1": x1, "y1": y1, "x2": x1 + l2 * math.sin(a2), "y2": y1 - l2 * math.cos(a2)}


def normal_modes(m1, m2, l1, l2, g) -> list[float]:
    """ω of the small-angle normal modes of a double pendulum of point masses."""
    M, L = m1 + m2, l1 + l2
    root = math.sqrt(M * (M * L * L - 4 * m1 * l1 * l2))
    return sorted(math.sqrt(g * (M * L + s * root) / (2 * m1 * l1 * l2)) for s in (-1, 1))


def test_conserves_energy_and_keeps_its_rods_for_20_s(hang_guard):
    raw = spec("double_pendulum", 20.0, 0.01, initial={"q": cartesian(0.5, 0.5)},
               solver=TIGHT)
    with hang_guard(120.0):
        tr = simulate(build(raw).experiment)
    assert tr.complete and tr.metadata["formulation"] == "lambda_dot"
    E = tr.energy
    # measured 7.7e-10 relative (2.0e-8 J on |E0| = 25.8 J); the residuals 2.4e-9
    assert np.max(np.abs(E - E[0])) <= 1e-8 * abs(E[0])
    assert np.max(np.abs(tr.residuals_holonomic)) <= 1e-8
    assert np.max(np.abs(tr.work_input)) == 0.0 and np.max(np.abs(tr.work_dissipated)) == 0.0
    # it really swings: both rods, through the hanging position
    x1 = tr.column("x1")
    assert x1.min() < -0.3 and x1.max() > 0.3


@pytest.mark.parametrize(("m1", "m2", "l1", "l2"), [(1.0, 1.0, 1.0, 1.0), (2.0, 0.5, 1.0, 0.7),
                                                    (0.3, 1.7, 0.6, 1.4)])
def test_small_angle_frequencies_are_the_normal_modes(m1, m2, l1, l2):
    params = {"m1": m1, "m2": m2, "l1": l1, "l2": l2}
    out = linearization({"name": "double_pendulum"}, cartesian(0.0, 0.0, l1, l2), params, None)
    got = out["undamped_frequencies_rad_s"]
    want = normal_modes(m1, m2, l1, l2, 9.81)
    assert len(got) == 2
    np.testing.assert_allclose(got, want, rtol=1e-6)
    assert out["equilibrium_residual"] < 1e-9 and max(map(abs, out["u_bar"])) < 1e-9


ANGLES = {  # the same pendulum in joint angles: a model written inline (define)
    "name": "double_pendulum_angles",
    "coordinates": {"theta1": {"unit": "rad"}, "theta2": {"unit": "rad"}},
    "parameters": {n: {"default": 1.0, "unit": u} for n, u in
                   (("m1", "kg"), ("m2", "kg"), ("l1", "m"), ("l2", "m"))}
    | {"g": {"default": 9.81, "unit": "m/s^2"}},
    "points": {"p1": "[l1*sin(theta1), -l1*cos(theta1)]"},
    "masses": {"bob1": {"mass": "m1", "position": "p1"},
               "bob2": {"mass": "m2", "position": "p1 + [l2*sin(theta2), -l2*cos(theta2)]"}},
    "potential": "m1*g*bob1[1] + m2*g*bob2[1]",
    "inputs": {"tau_shoulder": {"coordinate": "theta1"},
               "tau_elbow": {"power": "tau_elbow*(theta2_dot - theta1_dot)", "unit": "N·m"}},
    "formulation": {"method": "differentiated"},
}


def test_torques_by_virtual_power_move_it_as_in_joint_angles(hang_guard):
    """Constant joint torques on the Cartesian model (B(q) derived from the virtual power
    of atan2 angles) and on the joint-angle model (B constant [[1, −1], [0, 1]]): the same
    motion, to the integrators' tolerance."""
    a1, a2 = 0.3, 0.5
    torques = {"type": "constant", "inputs": {"tau_shoulder": 0.3, "tau_elbow": -0.2}}
    cart = spec("double_pendulum", 5.0, 0.01, initial={"q": cartesian(a1, a2)},
                controller=torques, solver=TIGHT)
    ang = spec("x", 5.0, 0.01, initial={"q": {"theta1": a1, "theta2": a2}},
               controller=torques, solver=TIGHT)
    ang["model"] = {"define": ANGLES}
    with hang_guard(120.0):
        c = simulate(build(cart).experiment)
        a = simulate(build(ang).experiment)
    assert c.complete and a.complete
    t1, t2 = a.column("theta1"), a.column("theta2")
    want = {"x1": np.sin(t1), "y1": -np.cos(t1), "x2": np.sin(t1) + np.sin(t2),
            "y2": -np.cos(t1) - np.cos(t2)}
    for k, v in want.items():
        assert np.max(np.abs(c.column(k) - v)) < 1e-7, k
    assert np.ptp(t1) > 0.5  # the torques do drive it
    # the same work done by the torques
    np.testing.assert_allclose(c.work_input, a.work_input, atol=1e-7)


def test_input_power_on_the_python_builder():
    """SystemBuilder.input_power: B's column is ∂rate/∂q̇; a unit column stays a DM."""
    b = SystemBuilder("angles")
    th1, _ = b.coordinate("theta1", "rad"), b.coordinate("theta2", "rad")
    b.point_mass(1.0, ca.vertcat(ca.sin(th1), -ca.cos(th1)))
    b.input("theta1", "tau_shoulder")
    b.input_power("tau_elbow", b.velocity("theta2") - b.velocity("theta1"), "N·m")
    s = b.build()
    assert s.input_names == ["tau_shoulder", "tau_elbow"]
    assert s.input_coordinates == ["theta1"]
    B = derive(s).Bu
    assert isinstance(B, ca.SX)
    np.testing.assert_array_equal(np.array(ca.evalf(B)), [[1.0, -1.0], [0.0, 1.0]])
    with pytest.raises(ValueError, match="linear in the velocities"):
        b.input_power("bad", b.velocity("theta1") ** 2)
    with pytest.raises(ValueError, match="duplicate input"):
        b.input("theta2", "tau_elbow")


def test_every_python_model_keeps_its_selection_matrix():
    """Models with generalized forces on coordinates only: B is the DM selection matrix
    it always was (their equations are bit-identical)."""
    from dde.models import MODELS
    from dde.models.declared import DeclaredModel
    from dde.terrain import terrain_from_spec

    for name, entry in MODELS.items():
        if isinstance(entry, DeclaredModel) and name == "double_pendulum":
            continue
        s = entry.build(terrain_from_spec({"type": "flat"}) if entry.uses_terrain else None)
        B = s.input_matrix()
        assert isinstance(B, ca.DM), name
        expected = np.zeros((s.n, len(s.input_coordinates)))
        for j, c in enumerate(s.input_coordinates):
            expected[s.coordinate_names.index(c), j] = 1.0
        np.testing.assert_array_equal(np.array(B), expected)
        assert s.input_names == [f"tau_{c}" for c in s.input_coordinates], name
