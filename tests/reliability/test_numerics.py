"""Numerical failure: diverging runs stop with a diagnostic and exit code 3.

Each case below is a spec for one of the shipped models (pendulum, rolling_disk,
flexible_wheel_2d) that really fails numerically: a stiff spring integrated with
a far too loose tolerance, an initial condition no state can satisfy, constraint
residuals past ``solver.max_residual``, NaN in the state. Every one must

- exit with code 3 and print ``simulation failed`` with the time, the state and
  (where there is one) the offending residual;
- keep the partial trajectory in ``results/<name>-failed/`` with ``complete =
  false`` in its HDF5 file and its ``run.json`` (both carrying the same failure);
- never create ``results/<name>`` and never count as up to date.

Bugs found in the simulator have regression tests at the end.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from dde.errors import SimulationFailure
from dde.io.hdf5 import read_trajectory
from dde.run.assemble import build
from dde.spec import load_spec
from tests.helpers import hang_guard

pytestmark = [pytest.mark.usefixtures("workdir"),
              pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning"),
              pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")]

REPO = Path(__file__).resolve().parents[2]


def wheel(**sections) -> dict:
    spec = {
        "name": "num-wheel",
        "model": {"name": "flexible_wheel_2d",
                  "params": {"m": 1.0, "r0": 1.0, "k": 100.0, "g": 9.81, "mu": 10.0}},
        "terrain": {"type": "flat"},
        "controller": {"type": "pd", "laws": {"tau_theta": {
            "coordinate": "theta", "kp": 100.0, "kd": 10.0,
            "desired": {"type": "ramp", "slope": 0.5}}}},
        "horizon": {"t_end": 0.5, "dt": 0.01},
        "outputs": {"rerun": False},
    }
    return _merge(spec, sections)


def pendulum(**sections) -> dict:
    spec = {
        "name": "num-pendulum",
        "model": {"name": "pendulum"},
        "initial": {"q": {"x": 1.0, "y": 0.0}},
        "horizon": {"t_end": 0.5, "dt": 0.01},
        "outputs": {"rerun": False},
    }
    return _merge(spec, sections)


def disk(**sections) -> dict:
    spec = {
        "name": "num-disk",
        "model": {"name": "rolling_disk"},
        "initial": {"qdot": {"x": 2.0, "theta": 0.4, "phi": 2.0}},
        "horizon": {"t_end": 0.5, "dt": 0.01},
        "outputs": {"rerun": False},
    }
    return _merge(spec, sections)


def _merge(base: dict, top: dict) -> dict:
    out = dict(base)
    for k, v in top.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) \
            else v
    return out


# id: (spec, what the diagnostic must say, residual name or None, stopped before t_end)
CASES = {
    # k = 1e6 N/m against m = 1 kg (ω ≈ 1000 rad/s) with explicit RK45 at rtol = atol = 0.5:
    # the no-slip constraint blows up within a fifth of a second
    "stiff-spring-loose-tolerance": (
        wheel(model={"params": {"k": 1.0e6}},
              solver={"method": "rk45", "rtol": 0.5, "atol": 0.5}),
        "nonholonomic constraint residual exceeded", "nonholonomic[0]"),
    # the bob at the pivot: no position satisfies x² + y² = l² near (0, 0) by Gauss–Newton
    "impossible-initial-position": (
        pendulum(initial={"q": {"x": 0.0, "y": 0.0}}),
        "initial position is not consistent", None),
    # the bob 3 m from the pivot of a 1 m rod, taken as given (consistent: false)
    "inconsistent-initial-taken-as-given": (
        pendulum(initial={"q": {"x": 3.0, "y": 0.0}, "consistent": False}),
        "holonomic constraint residual exceeded", "holonomic[0]"),
    # no stabilization (differentiated index reduction) with a loose tolerance: the rod
    # length drifts past max_residual = 1e-9
    "holonomic-drift-past-max-residual": (
        pendulum(formulation={"method": "differentiated"},
                 solver={"rtol": 1.0e-3, "atol": 1.0e-3, "max_residual": 1.0e-9}),
        "holonomic constraint residual exceeded", "holonomic[0]"),
    "nonholonomic-drift-past-max-residual": (
        disk(formulation={"method": "differentiated"},
             solver={"rtol": 1.0e-3, "atol": 1.0e-3, "max_residual": 1.0e-9}),
        "nonholonomic constraint residual exceeded", "nonholonomic[0]"),
    # a wheel of radius 0: singular mass matrix, the right-hand side is NaN
    "nan-state-lsoda": (
        wheel(initial={"q": {"r": 0.0}}, solver={"method": "lsoda"}),
        "non-finite state derivative", None),
    "nan-rhs-cvodes": (
        wheel(initial={"q": {"r": 0.0}}, solver={"method": "cvodes_bdf"}),
        "CV_FIRST_RHSFUNC_ERR", None),
    # two impulses of 1e308 on x_dot at t = 0.2 overflow the state to inf mid-run
    "overflowing-disturbance": (
        pendulum(disturbances=[{"t": 0.2, "state": "x_dot", "impulse": 1.0e308},
                               {"t": 0.2, "state": "x_dot", "impulse": 1.0e308}]),
        "non-finite state", None),
    # |x| = 1e300: the projection's residual x² + y² - l² overflows
    "overflowing-initial-position": (
        pendulum(initial={"q": {"x": 1.0e300, "y": 0.0}}),
        "constraint residual is not finite", None),
}


def write(workdir: Path, spec: dict) -> Path:
    path = workdir / f"{spec['name']}.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def _diagnostic_time(failure: dict) -> float:
    for key in ("t", "t_start"):
        if key in failure:
            return float(failure[key])
    raise AssertionError(f"no time in the diagnostic {failure}")


def _diagnostic_has_state(failure: dict) -> bool:
    return any(k in failure for k in ("state", "x_start", "q", "qd"))


@pytest.mark.parametrize("case", sorted(CASES))
def test_numerical_failure_exits_3_with_diagnostic_and_partial_trajectory(case, dde, workdir):
    spec, needle, residual = CASES[case]
    path = write(workdir, spec)
    name = spec["name"]
    with hang_guard(30):
        res = dde("run", path, "-q")
    assert res.exit_code == 3, (res.exit_code, res.output, res.exception)
    err = res.stderr  # (CasADi / SUNDIALS may print their own warnings before ours)
    err = err[err.index("simulation failed: "):]
    assert needle in err, (needle, err)
    assert "Traceback" not in res.output and "internal error" not in res.output
    assert "partial trajectory kept (complete = false)" in err
    assert any(ln.startswith(("  t:", "  t_start:")) for ln in err.splitlines()), err
    assert any(ln.startswith(("  state:", "  x_start:")) for ln in err.splitlines()), err
    if residual:
        assert f"  residual: {residual}" in err.splitlines(), err

    results = workdir / "results"
    assert sorted(p.name for p in results.iterdir()) == [f"{name}-failed"]  # no debris
    failed = results / f"{name}-failed"
    meta = json.loads((failed / "run.json").read_text())
    assert meta["complete"] is False and meta["name"] == name
    traj, attrs = read_trajectory(failed / "trajectory.h5")
    assert traj.complete is False
    assert traj.failure == json.loads(json.dumps(meta["failure"]))
    assert needle in json.dumps(traj.failure)
    assert _diagnostic_has_state(traj.failure)
    if residual:
        assert traj.failure["residual"] == residual
        assert abs(traj.failure["value"]) > spec.get("solver", {}).get("max_residual", 1e-2)
    t_fail = _diagnostic_time(traj.failure)
    assert len(traj.t) >= 1 and traj.t[0] == 0.0
    assert traj.t[-1] <= t_fail + 1e-12 and traj.t[-1] < spec["horizon"]["t_end"]
    assert attrs["spec_hash"] == meta["spec_hash"]
    assert (failed / "summary.csv").is_file()

    # a failed run is never up to date: running again fails again (does not skip)
    res2 = dde("run", path, "-q")
    assert res2.exit_code == 3 and "up to date" not in res2.output


def test_partial_trajectory_ends_at_the_first_offending_sample(dde, workdir):
    spec = pendulum(formulation={"method": "differentiated"},
                    solver={"rtol": 1.0e-3, "atol": 1.0e-3, "max_residual": 1.0e-6})
    assert dde("run", write(workdir, spec), "-q").exit_code == 3
    traj, _ = read_trajectory(workdir / "results" / "num-pendulum-failed" / "trajectory.h5")
    h = np.abs(traj.residuals_holonomic[:, 0])
    assert h[-1] > 1e-6 and np.all(h[:-1] <= 1e-6)  # kept up to and including the first
    assert traj.failure["t"] == traj.t[-1]
    assert traj.failure["value"] == pytest.approx(traj.residuals_holonomic[-1, 0], rel=1e-9)
    state = traj.failure["state"]
    assert set(state) >= set(traj.state_names)
    for j, n in enumerate(traj.state_names):
        assert state[n] == pytest.approx(traj.state[-1, j], rel=1e-9, abs=1e-12)


def test_impossible_initial_state_keeps_the_given_state_at_t0(dde, workdir):
    spec = pendulum(initial={"q": {"x": 0.0, "y": 0.0}, "qdot": {"x": 0.5}})
    assert dde("run", write(workdir, spec), "-q").exit_code == 3
    traj, _ = read_trajectory(workdir / "results" / "num-pendulum-failed" / "trajectory.h5")
    assert traj.t.tolist() == [0.0]
    assert traj.failure["stage"] == "initial state" and traj.failure["H"] == [-1.0]
    assert traj.final_state()["x_dot"] == 0.5  # as given, not projected


def test_failure_through_the_api_names_the_partial_folder(workdir):
    from dde.run.job import run_spec

    path = write(workdir, CASES["stiff-spring-loose-tolerance"][0])
    with pytest.raises(SimulationFailure) as info:
        run_spec(path)
    assert info.value.partial == (workdir / "results" / "num-wheel-failed").resolve()
    assert info.value.diagnostics["residual"] == "nonholonomic[0]"


def test_a_failed_destination_that_is_a_symlink_is_not_followed(dde, workdir, tmp_path_factory):
    """The -failed folder obeys the same path rules as the result folder."""
    outside = tmp_path_factory.mktemp("outside")
    (workdir / "results").mkdir()
    (workdir / "results" / "num-wheel-failed").symlink_to(outside, target_is_directory=True)
    res = dde("run", write(workdir, CASES["stiff-spring-loose-tolerance"][0]), "-q")
    assert res.exit_code == 3, res.output
    assert "partial_not_kept" in res.stderr and "symbolic link" in res.stderr
    assert "partial trajectory kept" not in res.stderr
    assert list(outside.iterdir()) == []


def test_the_fixed_cases_really_are_numerical(workdir):
    """Guard against a case that fails for a spec reason (it would not test anything)."""
    for case, (spec, _, _) in CASES.items():
        build(load_spec(write(workdir, spec)))  # valid specs, all of them
        assert case


# --------------------------------------------------------------------------- bugs fixed
# Regression tests of bugs found in the simulator (issue #10). Each was a strict
# xfail test until its fix landed.

SCIPY = ("rk45", "dop853", "radau", "lsoda", "bdf")
# IDAS (scikit-sundae) calls Python back too: the rolling disk in the gear formulation
GEAR_DISK = disk(formulation={"method": "gear"}, solver={"method": "idas"})


def _api_outcome(spec: dict, workdir: Path, seconds: float = 10.0):
    """simulate() through the runner's API: the trajectory or the exception."""
    from dde.simulate import simulate

    b = build(load_spec(write(workdir, spec)))
    with hang_guard(seconds):
        return simulate(b.experiment)


def _loop_copy(workdir: Path, spec: dict | None = None):
    """(experiment of ``spec``, default the pendulum; a copy of its closed loop with an
    empty function cache, to replace functions in; x0)."""
    import dataclasses

    from dde.simulate.run import initial_vector

    exp = build(load_spec(write(workdir, spec or pendulum()))).experiment
    return exp, dataclasses.replace(exp.loop, _cache={}), initial_vector(exp)


def test_bug_scipy_failure_with_list_sol_t(dde, workdir):
    """_integrate_scipy: a solve_ivp that failed before its first output sample has
    ``sol.t == []`` (a list), and ``sol.t.size`` raised AttributeError (exit 1).

    x_dot += 1e20 at t = 0.2: RK45's first step from t = 0.2 would need a step
    below 10 ulp(0.2). (The first reproduction, the wheel with RK45 at
    rtol = 1e-12, now runs to the end.)"""
    spec = pendulum(disturbances=[{"t": 0.2, "state": "x_dot", "impulse": 1.0e20}],
                    solver={"method": "rk45"})
    res = dde("run", write(workdir, spec), "-q")
    assert res.exit_code == 3, (res.output, res.exception)
    assert "Required step size is less than spacing between numbers" in res.stderr
    traj, _ = read_trajectory(workdir / "results" / "num-pendulum-failed" / "trajectory.h5")
    assert traj.failure["t"] == pytest.approx(0.2) and traj.t[-1] == pytest.approx(0.2)
    assert traj.failure["state"]["x_dot"] > 1e19


def test_bug_scipy_non_finite_initial_value(dde, workdir):
    """solve_ivp's ValueError for a non-finite y0 (after an overflowing disturbance)
    was an internal error; the disturbance is now checked in simulate() itself."""
    spec = pendulum(disturbances=[{"t": 0.2, "state": "x_dot", "impulse": 1.0e308},
                                  {"t": 0.2, "state": "x_dot", "impulse": 1.0e308}],
                    solver={"method": "rk45"})
    res = dde("run", write(workdir, spec), "-q")
    assert res.exit_code == 3, (res.output, res.exception)
    assert "simulation failed: simulation of num-pendulum failed: non-finite state" \
        in res.stderr


@pytest.mark.parametrize("method", [*SCIPY, "idas"])
def test_scipy_integrators_refuse_a_non_finite_initial_state(method, workdir):
    from dde.simulate.integrators import SolverOptions, integrate_segment

    exp, loop, x0 = _loop_copy(workdir, GEAR_DISK if method == "idas" else None)
    x0[exp.fos.state_names.index("x_dot")] = np.inf
    with pytest.raises(SimulationFailure) as info:
        integrate_segment(loop, x0, np.linspace(0.0, 0.1, 3), exp.param_vector(),
                          SolverOptions(method))
    assert f"{method} failed: non-finite initial state" in str(info.value)
    assert info.value.diagnostics["non_finite"] == ["x_dot"]
    assert info.value.diagnostics["t"] == 0.0


def test_bug_radau_nan_jacobian(dde, workdir):
    """Radau's LU raised ValueError ('array must not contain infs or NaNs') on the NaN
    Jacobian of a wheel of radius 0: an internal error instead of exit 3."""
    spec = wheel(initial={"q": {"r": 0.0}}, solver={"method": "radau"})
    res = dde("run", write(workdir, spec), "-q")
    assert res.exit_code == 3, (res.output, res.exception)
    assert "radau failed: non-finite state derivative at t = 0" in res.stderr
    assert "  non_finite: [" in res.stderr


@pytest.mark.parametrize("method", ["radau", "bdf"])
def test_a_non_finite_jacobian_stops_the_solve(method, workdir):
    """The Jacobian callback is guarded too (a healthy right-hand side, a NaN Jacobian)."""
    import casadi as ca

    from dde.simulate.integrators import SolverOptions, integrate_segment

    exp, loop, x0 = _loop_copy(workdir)
    jac = exp.loop.function("jac")
    t, x, p = (ca.SX.sym(n, jac.size1_in(i)) for i, n in enumerate("txp"))
    loop._cache["jac"] = ca.Function("nan_jac", [t, x, p], [jac(t, x, p) * np.nan])
    with pytest.raises(SimulationFailure) as info:
        integrate_segment(loop, x0, np.linspace(0.0, 0.1, 3), exp.param_vector(),
                          SolverOptions(method))
    assert "non-finite Jacobian of the state derivative" in str(info.value)
    assert set(info.value.diagnostics["state"]) == set(exp.fos.state_names)


# Both hung in C or in callbacks that swallow SIGALRM's exception, so they run as
# real ``dde run`` processes, side by side, each given HANG_CPU_S seconds of CPU time
# (RLIMIT_CPU: a hung process is killed by SIGXCPU whatever else loads the machine; the
# wall-clock wait below is only a last resort, far above it).
HANG_CPU_S = 60
OVERFLOW_SPEC = pendulum(initial={"q": {"x": 1.0, "y": 0.0}, "qdot": {"y": 1.0e150},
                                  "consistent": False},
                         solver={"max_residual": 1.0e300})


def _cpu_limit() -> None:  # runs in the child before exec
    import resource

    resource.setrlimit(resource.RLIMIT_CPU, (HANG_CPU_S, HANG_CPU_S + 5))


@pytest.fixture(scope="module")
def hang_outcomes(tmp_path_factory) -> dict[str, int | None]:
    """Exit code of ``dde run`` per scipy method on an overflowing state (a negative
    code: killed by a signal, SIGXCPU when it hung past its CPU budget)."""
    work = tmp_path_factory.mktemp("hangs")
    procs = {}
    for method in ("rk45", "lsoda"):
        spec = _merge(OVERFLOW_SPEC, {"name": f"hang-{method}", "solver": {"method": method}})
        path = work / f"{method}.yaml"
        path.write_text(yaml.safe_dump(spec))
        procs[method] = subprocess.Popen(
            [sys.executable, "-c", "from dde.cli.main import main; main()", "run", str(path),
             "-q"], cwd=work, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            preexec_fn=_cpu_limit)
    out: dict[str, int | None] = {}
    for method, proc in procs.items():
        try:
            out[method] = proc.wait(timeout=30 * HANG_CPU_S)
        except subprocess.TimeoutExpired:  # blocked without using CPU: not a dde outcome
            proc.kill()
            proc.wait()
            out[method] = None
    return out


def test_bug_rk45_hangs_on_overflowing_state(hang_outcomes):
    """RK45 never returned when y_dot = 1e150 (consistent: false): the first-step
    estimate is 0 (the derivative weighted by the tolerances overflows), so RK45
    crept forward from 10 ulp(0) at the pendulum's 1e150 rad/s; SIGTERM was lost in
    CasADi's argument conversion."""
    assert hang_outcomes["rk45"] == 3


def test_bug_lsoda_hangs_and_ignores_signals(hang_outcomes):
    """LSODA took steps of size 0 forever on the same state, and SIGTERM was lost."""
    assert hang_outcomes["lsoda"] == 3


@pytest.mark.parametrize("method", SCIPY)
def test_every_scipy_method_stops_on_the_overflowing_state(method, workdir):
    traj = _api_outcome(_merge(OVERFLOW_SPEC, {"solver": {"method": method}}), workdir)
    assert traj.complete is False
    assert traj.failure["message"].startswith(f"{method} failed: ")
    assert traj.failure["t"] == 0.0 and traj.failure["state"]["y_dot"] == 1.0e150
    assert traj.t.tolist() == [0.0]


def test_scipy_step_budget_is_max_num_steps_between_output_samples(workdir):
    """As SUNDIALS' mxstep (CV_TOO_MUCH_WORK): at most max_num_steps steps between two
    output samples, with the time and state reached and the samples before."""
    from dde.simulate.integrators import SolverOptions, integrate_segment

    exp, loop, x0 = _loop_copy(workdir)
    grid = np.linspace(0.0, 0.5, 6)
    opts = SolverOptions("rk45", rtol=1e-10, atol=1e-12, max_step=1e-3, max_num_steps=50)
    with pytest.raises(SimulationFailure) as info:
        integrate_segment(loop, x0, grid, exp.param_vector(), opts)
    d = info.value.diagnostics
    assert "more than max_num_steps = 50 steps before the next output time 0.1" \
        in str(info.value)
    assert 0.0 < d["t"] < 0.1 and d["step_size"] == pytest.approx(1e-3)
    assert info.value.partial.shape == (1, len(x0))  # grid[0] only
    X, stats = integrate_segment(loop, x0, grid, exp.param_vector(),
                                 SolverOptions("rk45", max_step=1e-3, max_num_steps=120))
    assert X.shape == (6, len(x0)) and stats["nsteps"] >= 500


@pytest.mark.parametrize("method", [*SCIPY, "idas"])
def test_an_interrupt_swallowed_in_a_callback_still_stops_a_scipy_solve(method, workdir):
    """CasADi's conversion of numpy arguments (``DM_from_array``) has a bare
    ``except:``: a KeyboardInterrupt raised by the SIGINT/SIGTERM handler while it
    runs is lost, and a long scipy solve went on. The next callback re-raises it."""
    from dde.simulate.integrators import SolverOptions, integrate_segment

    exp, loop, x0 = _loop_copy(workdir, GEAR_DISK if method == "idas" else None)
    name = "residual" if method == "idas" else "rhs"
    rhs = exp.loop.function(name)
    calls = []

    def swallowing(*args):  # CasADi, with the signal landing in its conversion code
        calls.append(1)
        if len(calls) == 20:
            try:
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(1.0)  # the handler runs here and raises KeyboardInterrupt
            except KeyboardInterrupt:
                pass
        return rhs(*args)

    loop._cache[name] = swallowing
    grid = np.linspace(0.0, 50.0, 11)
    with hang_guard(30), pytest.raises(KeyboardInterrupt):
        integrate_segment(loop, x0, grid, exp.param_vector(), SolverOptions(method))
    assert len(calls) == 20  # the very next callback raised
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored


def test_bug_non_finite_state_after_disturbance_is_named(workdir):
    """simulate() never checked the state after a disturbance: the failure was the
    integrator's next error (CV_FIRST_RHSFUNC_ERR) instead of 'non-finite state'."""
    spec = pendulum(disturbances=[{"t": 0.2, "state": "x_dot", "impulse": 1.0e308},
                                  {"t": 0.2, "state": "x_dot", "impulse": 1.0e308}])
    traj = _api_outcome(spec, workdir)
    assert traj.failure["message"] == "non-finite state"
    assert traj.failure["t"] == pytest.approx(0.2)
    assert traj.failure["state"]["x_dot"] == np.inf
    assert traj.failure["disturbance"] == "disturbances[1]: x_dot += 1e+308"
    assert traj.t[-1] == pytest.approx(0.2) and np.all(np.isfinite(traj.state))


def test_bug_projection_linalg_error_is_a_simulation_failure(workdir):
    """project_initial: numpy's LinAlgError (least squares on an overflowing residual)
    escaped simulate() (the runner converted it, the API did not)."""
    spec = pendulum(initial={"q": {"x": 1.0e300, "y": 0.0}})
    with pytest.raises(SimulationFailure) as info:
        _api_outcome(spec, workdir)
    assert "constraint residual is not finite" in str(info.value)
    assert info.value.diagnostics["H"] == [np.inf]


def test_a_consistent_disturbance_that_cannot_be_projected_keeps_the_partial(workdir):
    """The same projection failure from _apply_disturbances (consistent: true) was an
    exception that lost the trajectory up to the disturbance."""
    spec = pendulum(disturbances=[{"t": 0.2, "state": "x", "impulse": 1.0e300,
                                   "consistent": True}])
    traj = _api_outcome(spec, workdir)
    assert traj.complete is False
    assert traj.failure["message"].startswith("disturbed position is not consistent")
    assert traj.failure["t"] == pytest.approx(0.2) and traj.failure["stage"] == "disturbance"
    assert traj.failure["state"]["x"] == pytest.approx(1.0e300)
    assert len(traj.t) == 21 and traj.t[-1] == pytest.approx(0.2)


def test_samples_reached_before_an_integrator_failure_are_kept(workdir, monkeypatch):
    """An integrator that fails mid-chunk hands back the samples it reached: simulate()
    keeps them (trimmed like any chunk), so the partial trajectory ends at the failure,
    not at the previous chunk boundary."""
    import dde.simulate.run as run_mod

    real = run_mod.integrate_segment
    calls = []

    def failing_in_third_chunk(loop, x0, grid, p, opts):
        calls.append(grid)
        X, st = real(loop, x0, grid, p, opts)
        if len(calls) == 3:
            half = len(grid) // 2
            raise SimulationFailure("injected", {"t": float(grid[half])}, partial=X[: half + 1])
        return X, st

    monkeypatch.setattr(run_mod, "integrate_segment", failing_in_third_chunk)
    monkeypatch.setattr(run_mod, "MERGE_BELOW_WORK", -1.0)  # keep the 8 chunks
    spec = pendulum(horizon={"t_end": 8.0, "dt": 0.01})
    traj = run_mod.simulate(build(load_spec(write(workdir, spec))).experiment)
    third = calls[2]
    assert not traj.complete and traj.failure["message"] == "injected"
    assert traj.t[-1] == pytest.approx(third[len(third) // 2])
    direct = run_mod.simulate(build(load_spec(write(workdir, spec))).experiment)
    n = len(traj.t)
    np.testing.assert_array_equal(traj.state, direct.state[:n])


def test_a_casadi_failure_late_in_a_merged_chunk_keeps_the_samples_before_it(workdir,
                                                                             monkeypatch):
    """CasADi's integrators return no samples when they fail; the chunk is integrated
    again in pieces, so the partial trajectory ends just before the failure instead of
    at the previous chunk boundary (with merging: t = 0 for a cheap run)."""
    import dde.simulate.run as run_mod

    real = run_mod.integrate_segment
    T_FAIL = 3.0

    def fails_past_3s(loop, x0, grid, p, opts):
        if grid[-1] >= T_FAIL:
            raise SimulationFailure("cvodes_bdf failed: CV_CONV_FAILURE (injected)",
                                    {"t_start": float(grid[0])})
        return real(loop, x0, grid, p, opts)

    monkeypatch.setattr(run_mod, "integrate_segment", fails_past_3s)
    spec = pendulum(horizon={"t_end": 8.0, "dt": 0.01})
    traj = run_mod.simulate(build(load_spec(write(workdir, spec))).experiment)
    assert not traj.complete and "injected" in traj.failure["message"]
    # two levels of 8 pieces: the failing piece is at most 8 s / 64 long
    assert T_FAIL - 8.0 / 64 - 0.011 <= traj.t[-1] < T_FAIL
    assert np.all(np.isfinite(traj.state)) and np.all(np.diff(traj.t) > 0)


def test_bug_fuzz_infinite_energy_is_a_numerical_failure_without_nan_arithmetic(dde,
                                                                                workdir):
    """tests/reliability/test_fuzz.py::test_fuzz_numbers_run_or_fail_cleanly drew
    m = 1.7976931348623157e308 kg (the largest double, one of its EVIL_FLOATS) for the
    pendulum: a finite state, but E = m g y overflows to -inf (and λ̇ to NaN) at t = 0.
    The run failed (exit 3, the right-hand side is NaN at its first call), yet its
    partial trajectory carried E = -inf and the summary took inf − inf ("invalid value
    encountered in subtract", energy_drift NaN). Now the non-finite outputs are named
    in the diagnostics with the parameters, and nothing computes with them."""
    import warnings

    spec = pendulum(model={"params": {"m": 1.7976931348623157e308}},
                    initial={"q": {"x": 0.6, "y": -0.8}})
    path = write(workdir, spec)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # the module filter ignores them
        res = dde("run", path, "-q")
    assert res.exit_code == 3, (res.output, res.exception)
    err = res.stderr[res.stderr.index("simulation failed: "):]
    assert "  non_finite_outputs: {'t': 0.0, 'energy': -inf" in err, err
    assert "  parameters: {'m': 1.7976931348623157e+308" in err, err
    failed = workdir / "results" / "num-pendulum-failed"
    meta = json.loads((failed / "run.json").read_text())
    assert meta["complete"] is False
    assert meta["failure"]["non_finite_outputs"]["energy"] == -np.inf
    traj, _ = read_trajectory(failed / "trajectory.h5")
    assert traj.t.tolist() == [0.0] and np.all(np.isfinite(traj.state))
    row = (failed / "summary.csv").read_text().splitlines()
    assert dict(zip(row[0].split(","), row[1].split(","), strict=True))["energy_drift"] == ""
