"""Direct collocation (pipeline/control/collocation/) against analytic optima and the
known convergence orders of Gauss–Legendre (2d) and Radau IIA (2d − 1) collocation."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from dde.control.collocation import Problem, Signal, coefficients, evaluate_table, solve


def _args(nx: int, nc: int):
    return [ca.SX.sym("t"), ca.SX.sym("x", nx), ca.SX.sym("c", nc), ca.SX.sym("t0"),
            ca.SX.sym("h"), ca.SX.sym("p", 0)]


def _signal(args):
    t, _, c, t0, h, _ = args
    s = (t - t0) / h
    return sum(c[j] * s**j for j in range(c.numel()))


def _regulator(degree: int) -> Problem:
    """ẋ = u, min ∫₀¹ x² + u² dt, x(0) = 1: x = cosh(1 − t)/cosh 1, J* = tanh 1."""
    args = _args(1, degree)
    u = _signal(args)
    return Problem(ode=ca.Function("f", args, [u]), nx=1, signals=[Signal("u", degree - 1)],
                   x0=np.ones(1), p=np.zeros(0), t_final=1.0,
                   running=ca.Function("L", args, [args[1] ** 2 + u**2]))


@pytest.mark.parametrize(("scheme", "degree", "order"),
                         [("legendre", 2, 4), ("radau", 2, 3), ("radau", 3, 5)])
def test_refinement_converges_at_the_expected_order(scheme, degree, order):
    errors = []
    for n in (2, 4, 8):
        sol = solve(_regulator(degree), np.linspace(0, 1, n + 1), degree, scheme)
        assert sol.success
        errors.append(abs(sol.objective - np.tanh(1.0)))
    observed = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(observed - order) < 0.15), observed


def test_state_at_the_mesh_points_converges_too():
    sol = solve(_regulator(2), np.linspace(0, 1, 9), 2, "legendre")
    exact = np.cosh(1 - sol.breaks) / np.cosh(1.0)
    assert np.max(np.abs(sol.states[:, 0] - exact)) < 1e-6


def test_quadrature_weights_integrate_polynomials():
    for scheme, exact_degree in (("legendre", 5), ("radau", 4)):
        tau, C, D, B = coefficients(3, scheme)
        for k in range(exact_degree + 1):
            assert B[1:] @ tau[1:] ** k == pytest.approx(1 / (k + 1), abs=1e-13)
        assert D.sum() == pytest.approx(1.0)  # constants extrapolate exactly
        assert np.allclose(C.sum(axis=0), 0.0)  # the derivative of a constant is 0


def test_table_evaluates_monomials_in_local_time():
    breaks = np.array([0.0, 1.0, 3.0])
    coef = np.array([[1.0, 2.0], [5.0, -1.0]])
    assert evaluate_table(breaks, coef, [0.5, 1.0, 2.0, 3.0]).tolist() == [2.0, 5.0, 4.5, 4.0]


def test_threads_give_the_same_answer_bit_for_bit():
    """``Problem.threads`` only spreads the mapped functions' columns over threads: a
    nonlinear problem (ẋ = sin x + u, min ∫ x² + u², x(0) = 1) solved on 1 and on 2
    threads takes the same iterations to the same numbers, exactly."""
    import dataclasses

    args = _args(1, 3)
    u = _signal(args)
    x = args[1]
    base = Problem(ode=ca.Function("f", args, [ca.sin(x) + u]), nx=1,
                   signals=[Signal("u", 2)], x0=np.ones(1), p=np.zeros(0), t_final=2.0,
                   running=ca.Function("L", args, [x**2 + u**2]))
    mesh = np.linspace(0, 1, 41)
    one = solve(base, mesh, 3, "radau", ipopt={"print_level": 0})
    two = solve(dataclasses.replace(base, threads=2), mesh, 3, "radau",
                ipopt={"print_level": 0})
    assert one.success and two.success and one.iterations == two.iterations
    assert one.objective == two.objective
    assert np.array_equal(one.coll_states, two.coll_states)
    assert np.array_equal(one.coefficients["u"], two.coefficients["u"])


def _dae_args(nx: int, nz: int, nc: int):
    return [ca.SX.sym("t"), ca.SX.sym("x", nx), ca.SX.sym("xd", nx), ca.SX.sym("z", nz),
            ca.SX.sym("c", nc), ca.SX.sym("t0"), ca.SX.sym("h"), ca.SX.sym("p", 0)]


def _oscillator(transcription: str) -> Problem:
    """q̈ = z, 0 = z + sin q − u (a pendulum-like DAE with one algebraic variable),
    min ∫ q² + u² over 3 s from q = 1 at rest: the explicit ODE is ẋ = (q̇, u − sin q)."""
    args = _args(2, 3)
    t, x, c, t0, h, p = args
    u = _signal(args)
    ode = ca.Function("f", args, [ca.vertcat(x[1], u - ca.sin(x[0]))])
    dargs = _dae_args(2, 1, 3)
    dt, dx, dxd, dz, dc, dt0, dh, dp = dargs
    du = _signal([dt, dx, dc, dt0, dh, dp])
    dae = ca.Function("F", dargs, [ca.vertcat(dxd[0] - dx[1], dxd[1] - dz[0],
                                              dz[0] + ca.sin(dx[0]) - du)])
    zg = ca.Function("zg", args, [u - ca.sin(x[0])])
    return Problem(ode=ode, nx=2, signals=[Signal("u", 2)], x0=np.array([1.0, 0.0]),
                   p=np.zeros(0), t_final=3.0, running=ca.Function("L", args, [x[0]**2 + u**2]),
                   dae=dae, nz=1, z_guess=zg, transcription=transcription)


def test_implicit_and_explicit_transcriptions_reach_the_same_optimum():
    """Collocating the DAE (z a variable at every collocation point) or its ODE is the
    same discrete problem: the same optimum, to IPOPT's tolerance."""
    mesh = np.linspace(0, 1, 13)
    sols = {tr: solve(_oscillator(tr), mesh, 3, "radau", ipopt={"tol": 1e-12})
            for tr in ("implicit", "explicit")}
    imp, exp = sols["implicit"], sols["explicit"]
    assert imp.success and exp.success
    assert imp.objective == pytest.approx(exp.objective, rel=1e-10)
    assert np.max(np.abs(imp.coll_states - exp.coll_states)) < 1e-8
    assert np.max(np.abs(imp.coefficients["u"] - exp.coefficients["u"])) < 1e-7
    # z at the collocation points is q̈ there: u − sin q (u of the point's own interval)
    tau = coefficients(3, "radau")[0][1:]
    c = imp.coefficients["u"]
    u = sum(c[:, j:j + 1] * tau[None, :] ** j for j in range(3))
    q = imp.coll_states[:, 1:, 0]
    assert np.max(np.abs(imp.algebraic[:, :, 0] - (u - np.sin(q)))) < 1e-8
    assert imp.stats["n_variables"] == exp.stats["n_variables"] + 12 * 3


def test_tied_intervals_carry_one_polynomial_and_smooth_signals_their_derivative():
    """groups: intervals 2k and 2k + 1 carry one quadratic (every derivative equal where
    they meet); smooth = 1: the derivative of a continuous signal is continuous."""
    import dataclasses

    pb = _oscillator("implicit")
    mesh = np.linspace(0, 1, 9)
    sol = solve(pb, mesh, 3, "radau", groups=np.repeat(np.arange(4), 2))
    assert sol.success
    t = np.linspace(0, 3, 301)
    for k in range(0, 8, 2):  # the second interval's polynomial continues the first's
        a, b = sol.breaks[k], sol.breaks[k + 2]
        c0 = sol.coefficients["u"][k]
        inside = (t >= a) & (t < b)
        s = (t[inside] - a) / (sol.breaks[k + 1] - a)
        assert np.max(np.abs(sol.signal("u", t[inside])
                             - sum(c0[j] * s**j for j in range(3)))) < 1e-10
    smooth = dataclasses.replace(pb, signals=[Signal("u", 2, continuous=True, smooth=1)])
    sol = solve(smooth, mesh, 3, "radau")
    c = sol.coefficients["u"]
    h = np.diff(sol.breaks)
    value_end, rate_end = c.sum(axis=1), (c[:, 1] + 2 * c[:, 2]) / h
    assert np.max(np.abs(value_end[:-1] - c[1:, 0])) < 1e-10
    assert np.max(np.abs(rate_end[:-1] - c[1:, 1] / h[1:])) < 1e-10


def test_the_defects_predict_the_integrated_miss():
    """ẋ = −x + 5 sin(3 t) u (linear in x, u on 6 coarse intervals): each interval's
    defect (CVODES from its mesh state) carried to T by the collocation's linearization
    predicts x(T) of one integration over the whole horizon, to first order (here: the
    dynamics are linear, so to the integrator's accuracy)."""
    from scipy.integrate import solve_ivp

    from dde.control.collocation import interval_defects, propagated_defects

    args = _args(1, 2)
    t, x, c, t0, h, p = args
    u = _signal(args)
    ode = ca.Function("f", args, [-x + 5 * ca.sin(3 * t) * u])
    X = ca.SX.sym("X", 1)
    T = ca.SX.sym("T")
    pb = Problem(ode=ode, nx=1, signals=[Signal("u", 1)], x0=np.array([1.0]), p=np.zeros(0),
                 t_final=4.0, running=ca.Function("L", args, [u**2]),
                 terminal=ca.Function("e", [X, T], [X]), terminal_target=np.array([0.5]))
    sol = solve(pb, np.linspace(0, 1, 7), 3, "radau", ipopt={"tol": 1e-12})
    assert sol.success
    d = interval_defects(pb, sol)
    predicted, contrib = propagated_defects(pb, sol, d)
    assert contrib.shape == (6, 1)
    f = lambda tt, y: -y + 5 * np.sin(3 * tt) * sol.signal("u", tt)  # noqa: E731
    end = solve_ivp(f, (0, 4.0), [1.0], rtol=1e-12, atol=1e-14, max_step=0.01).y[0, -1]
    miss = end - 0.5
    assert abs(miss) > 1e-4  # the coarse mesh misses
    assert predicted[0] == pytest.approx(miss, rel=2e-3)
