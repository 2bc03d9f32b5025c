"""3D flexible disk (4.19–4.35): geometry, mass matrix, reduction to the 2D wheel,
Figs. 4.7 and 4.9 phase by phase, the static analysis 4.34–4.35."""

import casadi as ca
import numpy as np
import pytest

from dde.mechanics import derive
from dde.models.common import rotation_y, rotation_z
from dde.models.flexible_disk_3d import build, geometry
from dde.terrain import gradient, terrain_from_spec
from tests.helpers import run, spec

G, K, M, R_I = 9.81, 100.0, 1.0, 1.0
R_STATIC = R_I - M * G / K
LAMBDA_DOT = {"method": "lambda_dot", "gamma": 1.0}
TIGHT = {"method": "cvodes_bdf", "rtol": 1e-10, "atol": 1e-12}
BUMP = {"type": "gaussian", "center": [10.0, 0.0], "amplitude": 1.0, "sigma": [1.0, 1.0]}
STEP = {"type": "step", "z0": 0.0, "z1": 0.5, "direction": [1.0, 0.0], "position": 10.0,
        "width": 1.0}
# an asymmetric terrain for the geometry checks: a tilted off-axis bump on a washboard
ROUGH = {"type": "sum", "terms": [
    {"type": "gaussian", "center": [1.0, -0.5], "amplitude": 0.7, "sigma": [1.3, 0.8]},
    {"type": "sinusoid", "amplitude": 0.1, "wavelength": 3.0, "direction": [0.6, 0.8]}]}


def pd(name: str, coordinate: str, desired) -> dict:
    return {"type": "pd", "laws": {name: {"coordinate": coordinate, "kp": 100.0, "kd": 10.0,
                                          "desired": desired}}}


DRIVE = pd("tau_phi", "phi", {"type": "ramp", "slope": 0.5})  # phi_d = 0.5 t (assumed, 4.17)


def plane(deg: float) -> dict:
    """An inclined plane of slope ``deg`` near x = 0: a step of very large width."""
    w = 1e4
    a = w * np.tan(np.radians(deg)) / 2
    return {"type": "step", "z0": -a, "z1": a, "direction": [1.0, 0.0], "position": 0.0,
            "width": w}


def _numeric(system, expr):
    return ca.Function("f", [system.q, system.qd, system.p], [expr])


def _random_states(rng, n):
    for _ in range(n):
        q = np.array([rng.uniform(-2, 4), rng.uniform(-2, 2), rng.uniform(-np.pi, np.pi),
                      rng.uniform(-np.pi, np.pi), rng.uniform(0.6, 1.1)])
        yield q, rng.normal(size=5)


# --------------------------------------------------------------------------- geometry
def test_centre_is_above_the_ground_at_distance_r_normal_to_the_rolling_direction():
    terrain = terrain_from_spec(ROUGH)
    system = build(terrain)
    p = system.parameter_vector()
    fc = _numeric(system, ca.vertcat(system.points["center"], system.points["contact"]))
    rng = np.random.default_rng(1)
    for q, qd in _random_states(rng, 40):
        out = np.array(fc(q, qd, p)).ravel()
        c, P = out[:3], out[3:]
        d = c - P
        assert np.linalg.norm(d) == pytest.approx(q[4], rel=1e-12)
        assert d[2] > 0.5 * q[4]  # above the ground (|ε| < 60° on this terrain)
        gx, gy = np.asarray(gradient(terrain, q[0], q[1]), float)
        slope = gx * np.cos(q[2]) + gy * np.sin(q[2])
        tangent = np.array([np.cos(q[2]), np.sin(q[2]), slope])  # terrain curve in the wheel plane
        assert abs(d @ tangent) < 1e-12
        assert abs(d @ np.array([-np.sin(q[2]), np.cos(q[2]), 0.0])) < 1e-12  # in the wheel plane
        # and the numeric helper used by figures and the scene agrees
        _f, _e, c_np = geometry(terrain, [q[0]], [q[1]], [q[2]], [q[4]])
        assert np.allclose(c_np[0], c, atol=1e-12)


def test_mass_matrix_symmetric_positive_definite_and_ring_kinetic_energy():
    terrain = terrain_from_spec(BUMP)
    system = build(terrain)
    eom = derive(system)
    p = system.parameter_vector()
    vc = ca.jtimes(system.points["center"], system.q, system.qd)
    x, y, th, ph, r = (system.q[i] for i in range(5))
    xd, yd, thd, phd, rd = (system.qd[i] for i in range(5))
    T_ring = 0.5 * M * ca.dot(vc, vc) + 0.5 * M * rd**2 + 0.5 * M * r**2 * phd**2 \
        + 0.25 * M * r**2 * thd**2
    f = _numeric(system, ca.vertcat(ca.vec(eom.M), system.kinetic, T_ring))
    rng = np.random.default_rng(7)
    for q, qd in _random_states(rng, 30):
        q[0] = rng.uniform(6, 14)  # over the bump
        out = np.array(f(q, qd, p)).ravel()
        Mq = out[:25].reshape(5, 5)
        assert np.allclose(Mq, Mq.T, atol=1e-12)
        assert np.linalg.eigvalsh(Mq).min() > 1e-3
        assert out[25] == pytest.approx(qd @ Mq @ qd / 2, rel=1e-10)
        assert out[25] == pytest.approx(out[26], rel=1e-10)  # six points = a ring (J = m r²)


def test_material_no_slip_option_stops_the_rim_at_the_contact():
    """With material_no_slip = 1 the rim material point at the contact has zero velocity;
    with the printed 4.25–4.26 it slides along the wheel-plane tangent by r ε̇."""
    terrain = terrain_from_spec(ROUGH)
    system = build(terrain)
    eom = derive(system)
    q_s, qd_s = system.q, system.qd
    th, ph, r = q_s[2], q_s[3], q_s[4]
    a0 = ca.SX.sym("a0")  # material angle offset of the rim point now at the contact
    rim = system.points["center"] + rotation_z(th) @ rotation_y(ph + a0) @ ca.vertcat(r, 0, 0)
    v_rim = ca.jtimes(rim, q_s, qd_s)
    f = ca.Function("f", [q_s, qd_s, system.p, a0], [v_rim, eom.A_N, eom.N])
    names = system.parameter_names
    rng = np.random.default_rng(3)
    for s_mat in (1.0, 0.0):
        p = system.parameter_vector({"material_no_slip": s_mat})
        worst = 0.0
        for q, qd in _random_states(rng, 20):
            _f, eps, _c = geometry(terrain, [q[0]], [q[1]], [q[2]], [q[4]])
            a_contact = np.pi / 2 - eps[0] - q[3]
            _, A, N0 = (np.array(v, float) for v in f(q, qd, p, a_contact))
            qd = qd - np.linalg.lstsq(A, N0.ravel(), rcond=None)[0]  # N is linear in q̇
            v = np.array(f(q, qd, p, a_contact)[0], float).ravel()
            assert np.max(np.abs(np.array(f(q, qd, p, a_contact)[2]))) < 1e-12
            worst = max(worst, float(np.max(np.abs(v))))
        if s_mat == 1.0:
            assert worst < 1e-12
        else:
            assert worst > 1e-2
    assert "material_no_slip" in names


# --------------------------------------------------------------------------- 2D reduction
def test_flat_ground_reproduces_the_2d_wheel_in_any_heading():
    theta0 = 0.7
    tr3, _ = run(spec("flexible_disk_3d", 5.0, 0.01, terrain={"type": "flat"}, controller=DRIVE,
                      formulation=LAMBDA_DOT, solver=TIGHT, initial={"q": {"theta": theta0}}))
    tr2, _ = run(spec("flexible_wheel_2d", 5.0, 0.01, terrain={"type": "flat"},
                      controller=pd("tau_theta", "theta", {"type": "ramp", "slope": 0.5}),
                      formulation=LAMBDA_DOT, solver=TIGHT))
    s = tr2.column("x")
    assert s[-1] > 2.0  # it does move forward
    assert np.max(np.abs(tr3.column("r") - tr2.column("r"))) < 1e-7
    assert np.max(np.abs(tr3.column("phi") - tr2.column("theta"))) < 1e-7
    assert np.max(np.abs(tr3.column("x") - s * np.cos(theta0))) < 1e-7
    assert np.max(np.abs(tr3.column("y") - s * np.sin(theta0))) < 1e-7
    assert np.max(np.abs(tr3.column("theta") - theta0)) < 1e-12
    # the centrifugal radius of 4.12 at φ̇ = 0.5 rad/s
    assert tr3.column("r")[-1] == pytest.approx((K * R_I - M * G) / (K - M * 0.25), rel=1e-5)


# --------------------------------------------------------------------------- Fig. 4.7
@pytest.fixture(scope="module")
def bump_run():
    tr, b = run(spec("flexible_disk_3d", 40.0, 0.01, terrain=BUMP, controller=DRIVE,
                     formulation=LAMBDA_DOT, solver={"rtol": 1e-9, "atol": 1e-11}))
    return tr, b


def test_fig_4_7b_radius_up_dip_at_top_up_again_and_back(bump_run):
    tr, _ = bump_run
    x, r = tr.column("x"), tr.column("r")
    assert x[-1] > 15.0  # crossed the bump
    flat = r[(x > 4) & (x < 6)].mean()
    assert flat == pytest.approx((K * R_I - M * G) / (K - M * 0.25), abs=1e-4)
    # going up: r rises to a maximum near the steepest point x = 9
    up = (x > 8) & (x < 9.8)
    r_up, x_up = r[up].max(), x[up][np.argmax(r[up])]
    assert r_up > flat + 0.01 and 8.7 < x_up < 9.4
    # near the top: a dip well below both maxima
    top = r[np.argmin(np.abs(x - 10.0))]
    down = (x > 10.2) & (x < 12)
    r_down = r[down].max()
    assert top < r_up - 0.005 and top < r_down - 0.005
    # going down: up to the maximum again, then back to the flat value
    assert r_down > flat + 0.01 and abs(r_down - r_up) < 2e-3
    assert abs(r[x > x[-1] - 1].mean() - flat) < 1e-4
    # the order of the phases in time
    t = tr.t
    t_up, t_top = t[up][np.argmax(r[up])], t[np.argmin(np.abs(x - 10.0))]
    t_down = t[down][np.argmax(r[down])]
    assert t_up < t_top < t_down


def test_fig_4_7a_x_velocity_dips_peaks_over_top_dips_and_settles(bump_run):
    tr, _ = bump_run
    x, xd = tr.column("x"), tr.column("x_dot")
    v0 = xd[(x > 4) & (x < 6)].mean()
    dip_up = xd[(x > 8) & (x < 9.8)].min()
    peak = xd[(x > 9.5) & (x < 10.5)].max()
    dip_down = xd[(x > 10.2) & (x < 12)].min()
    assert dip_up < v0 - 0.03 and dip_down < v0 - 0.03
    assert peak > v0 + 0.03  # "sharp increase as the disk goes over the bump"
    assert abs(xd[x > x[-1] - 1].mean() - v0) < 1e-4


def test_no_slip_residuals_over_the_bump_and_planar_motion(bump_run):
    tr, _ = bump_run
    assert np.max(np.abs(tr.residuals_nonholonomic)) < 1e-6
    assert np.max(np.abs(tr.column("y"))) < 1e-9  # symmetric bump: stays on y = 0
    assert np.max(np.abs(tr.column("theta"))) < 1e-9


def test_bump_run_is_the_2d_wheel_over_the_2d_bump(bump_run):
    """4.2: "these results are identical to the 2 dimensional case"."""
    tr3, _ = bump_run
    tr2, _ = run(spec("flexible_wheel_2d", 40.0, 0.01, terrain=BUMP,
                      controller=pd("tau_theta", "theta", {"type": "ramp", "slope": 0.5}),
                      formulation=LAMBDA_DOT, solver={"rtol": 1e-9, "atol": 1e-11}))
    assert np.max(np.abs(tr3.column("r") - tr2.column("r"))) < 1e-6
    assert np.max(np.abs(tr3.column("x") - tr2.column("x"))) < 1e-5


# --------------------------------------------------------------------------- Fig. 4.9
def test_fig_4_9_step_x_velocity_drops_rises_settles_radius_dips_first():
    tr, b = run(spec("flexible_disk_3d", 40.0, 0.01, terrain=STEP, controller=DRIVE,
                     formulation=LAMBDA_DOT, solver={"rtol": 1e-9, "atol": 1e-11}))
    x, xd, r, t = tr.column("x"), tr.column("x_dot"), tr.column("r"), tr.t
    assert x[-1] > 15.0
    v0 = xd[(x > 4) & (x < 6)].mean()
    across = (x > 8.5) & (x < 11.5)
    va, ta = xd[across], t[across]
    i_min = int(np.argmin(va))
    i_max = i_min + int(np.argmax(va[i_min:]))
    assert va[i_min] < v0 - 0.05  # first it drops
    assert va[i_max] > v0 + 0.03 and ta[i_max] > ta[i_min]  # then rises to a maximum
    assert np.max(np.abs(xd[x > x[-1] - 2] - v0)) < 1e-3  # then settles on the plateau
    # z velocity of the contact rises, then back to 0
    zc, _e, _c = geometry(b.experiment.terrain, x, tr.column("y"), tr.column("theta"), r)
    zd = np.gradient(zc, t)
    assert zd.max() > 0.1 and np.max(np.abs(zd[x > x[-1] - 2])) < 1e-4
    assert zc[-1] == pytest.approx(0.5, abs=1e-6)
    # radius: a slight dip at the foot, then a maximum, then back
    flat = r[(x > 4) & (x < 6)].mean()
    foot = r[(x > 8.5) & (x < 9.6)].min()
    assert flat - 1e-3 < foot < flat - 5e-5
    i_rmax = int(np.argmax(r[across]))
    assert r[across][i_rmax] > flat + 5e-3
    assert t[(x > 8.5) & (x < 9.6)][np.argmin(r[(x > 8.5) & (x < 9.6)])] < ta[i_rmax]
    assert abs(r[x > x[-1] - 1].mean() - flat) < 1e-4
    assert np.max(np.abs(tr.residuals_nonholonomic)) < 1e-6


# --------------------------------------------------------------------------- 4.34–4.35
@pytest.mark.parametrize("deg", [12.0, 27.0])
def test_static_disk_on_a_slope_matches_4_34_and_4_35(deg):
    tr, b = run(spec("flexible_disk_3d", 8.0, 0.01, terrain=plane(deg), formulation=LAMBDA_DOT,
                     controller=pd("tau_phi", "phi", 0.0), solver=TIGHT))
    x, r = tr.column("x"), tr.column("r")
    _f, eps, _c = geometry(b.experiment.terrain, x, tr.column("y"), tr.column("theta"), r)
    e = eps[-1]
    assert np.degrees(e) == pytest.approx(deg, abs=1e-6)
    assert r[0] == pytest.approx(R_STATIC, abs=1e-12)  # starts from the flat radius ...
    assert r[-1] == pytest.approx(R_I - M * G * np.cos(e) / K, abs=1e-8)  # ... settles at 4.35
    assert abs(tr.column("x_dot")[-1]) < 1e-7  # held at rest
    f_t = tr.column("lambda_1_dot")[-1] * np.cos(e)  # contact force along the slope
    assert f_t / M == pytest.approx(G * np.sin(e), rel=1e-7)  # 4.34, m g sin ε = m a
    assert tr.column("tau_phi")[-1] / (M * r[-1]) == pytest.approx(G * np.sin(e), rel=1e-7)


def test_released_disk_rolls_down_at_half_of_4_34():
    """4.34 read as the acceleration of a free rolling disk omits J = m r²: a = g sin ε / 2."""
    deg = 20.0
    tr, _ = run(spec("flexible_disk_3d", 0.05, 0.001, terrain=plane(deg), formulation=LAMBDA_DOT,
                     controller={"type": "constant"}, solver=TIGHT))
    speed = tr.column("x_dot") / np.cos(np.radians(deg))
    a = np.polyfit(tr.t[tr.t <= 0.01 + 1e-12], speed[tr.t <= 0.01 + 1e-12], 1)[0]
    assert a == pytest.approx(-G * np.sin(np.radians(deg)) / 2, rel=1e-4)  # downhill, −x
