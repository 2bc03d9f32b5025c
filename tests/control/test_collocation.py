"""Direct collocation (pipeline/control/collocation.py) against analytic optima and the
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
