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

Failures found in code outside the runner are strict xfail tests at the end.
"""

from __future__ import annotations

import contextlib
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from pipeline.build import build
from pipeline.errors import SimulationFailure
from pipeline.io.hdf5 import read_trajectory
from pipeline.spec import load_spec

pytestmark = [pytest.mark.usefixtures("workdir"),
              pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")]

REPO = Path(__file__).resolve().parents[1]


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
        "non-finite state", None),
    "nan-rhs-cvodes": (
        wheel(initial={"q": {"r": 0.0}}, solver={"method": "cvodes_bdf"}),
        "CV_FIRST_RHSFUNC_ERR", None),
    # two impulses of 1e308 on x_dot at t = 0.2 overflow the state to inf mid-run
    "overflowing-disturbance": (
        pendulum(disturbances=[{"t": 0.2, "state": "x_dot", "impulse": 1.0e308},
                               {"t": 0.2, "state": "x_dot", "impulse": 1.0e308}]),
        "cvodes_bdf failed", None),
    # |x| = 1e300: the projection's least squares overflows (LinAlgError in numpy)
    "overflowing-initial-position": (
        pendulum(initial={"q": {"x": 1.0e300, "y": 0.0}}),
        "LinAlgError", None),
}


def write(workdir: Path, spec: dict) -> Path:
    path = workdir / f"{spec['name']}.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


@contextlib.contextmanager
def hang_guard(seconds: float):
    def _raise(signum, frame):
        raise TimeoutError(f"did not finish within {seconds} s")

    old = signal.signal(signal.SIGALRM, _raise)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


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
    from pipeline.runner import run_spec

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


# --------------------------------------------------------------------------- bugs found


def _api_outcome(spec: dict, workdir: Path, seconds: float = 10.0):
    """simulate() through the runner's API: the trajectory or the exception."""
    from pipeline.simulate import simulate

    b = build(load_spec(write(workdir, spec)))
    with hang_guard(seconds):
        return simulate(b.experiment)


@pytest.mark.xfail(strict=True, reason="BUG: pipeline/simulate/integrators.py "
                   "_integrate_scipy: `sol.t.size` on a failed solve_ivp whose sol.t is a "
                   "list raises AttributeError (internal error, exit 1) instead of "
                   "SimulationFailure; use np.asarray(sol.t).size")
def test_bug_scipy_failure_with_list_sol_t(dde, workdir):
    # RK45 at rtol = 1e-12 on the wheel: solve_ivp gives up at the first step
    spec = wheel(horizon={"t_end": 0.05, "dt": 0.01},
                 solver={"method": "rk45", "rtol": 1.0e-12, "atol": 1.0e-12})
    res = dde("run", write(workdir, spec), "-q")
    assert res.exit_code == 3, (res.output, res.exception)


@pytest.mark.xfail(strict=True, reason="BUG: pipeline/simulate/integrators.py "
                   "_integrate_scipy: solve_ivp's ValueError for a non-finite y0 (here after "
                   "an overflowing disturbance) escapes as an internal error; check "
                   "np.isfinite(x0) first / catch ValueError into SimulationFailure")
def test_bug_scipy_non_finite_initial_value(dde, workdir):
    spec = pendulum(disturbances=[{"t": 0.2, "state": "x_dot", "impulse": 1.0e308},
                                  {"t": 0.2, "state": "x_dot", "impulse": 1.0e308}],
                    solver={"method": "rk45"})
    res = dde("run", write(workdir, spec), "-q")
    assert res.exit_code == 3, (res.output, res.exception)


@pytest.mark.xfail(strict=True, reason="BUG: pipeline/simulate/integrators.py "
                   "_integrate_scipy: Radau's LU raises ValueError ('array must not contain "
                   "infs or NaNs') on a NaN Jacobian (a wheel of radius 0): internal error "
                   "instead of SimulationFailure")
def test_bug_radau_nan_jacobian(dde, workdir):
    spec = wheel(initial={"q": {"r": 0.0}}, solver={"method": "radau"})
    res = dde("run", write(workdir, spec), "-q")
    assert res.exit_code == 3, (res.output, res.exception)


# Both hang in C or in callbacks that swallow SIGALRM's exception, so they run as
# real ``dde run`` processes, side by side, given HANG_S seconds.
HANG_S = 10.0
OVERFLOW_SPEC = pendulum(initial={"q": {"x": 1.0, "y": 0.0}, "qdot": {"y": 1.0e150},
                                  "consistent": False},
                         solver={"max_residual": 1.0e300})


@pytest.fixture(scope="module")
def hang_outcomes(tmp_path_factory) -> dict[str, int | None]:
    """Exit code of ``dde run`` per scipy method on an overflowing state (None: hung)."""
    work = tmp_path_factory.mktemp("hangs")
    procs = {}
    for method in ("rk45", "lsoda"):
        spec = _merge(OVERFLOW_SPEC, {"name": f"hang-{method}", "solver": {"method": method}})
        path = work / f"{method}.yaml"
        path.write_text(yaml.safe_dump(spec))
        procs[method] = subprocess.Popen(
            [sys.executable, "-c", "from pipeline.cli import main; main()", "run", str(path),
             "-q"], cwd=work, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + HANG_S
    out: dict[str, int | None] = {}
    for method, proc in procs.items():
        try:
            out[method] = proc.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGTERM)  # does Ctrl-C / SIGTERM still work?
            try:
                proc.wait(timeout=3)
                out[method] = None
                out[f"{method}-term"] = proc.returncode
            except subprocess.TimeoutExpired:
                out[method] = out[f"{method}-term"] = None
                proc.kill()
                proc.wait()
    return out


@pytest.mark.xfail(strict=True, reason="BUG: pipeline/simulate/integrators.py "
                   "_integrate_scipy: RK45 never returns when the state overflows (initial "
                   "y_dot = 1e150, consistent: false): solve_ivp's step size becomes NaN and "
                   "its loop never ends, and SIGTERM does not stop it either; check "
                   "finiteness of f(x0) and of each step, or bound the number of steps "
                   "(max_num_steps is not passed to scipy)")
def test_bug_rk45_hangs_on_overflowing_state(hang_outcomes):
    assert hang_outcomes["rk45"] == 3


@pytest.mark.xfail(strict=True, reason="BUG: pipeline/simulate/integrators.py "
                   "_integrate_scipy: LSODA never returns on the same overflowing state, "
                   "and SIGTERM does not stop it (the exception raised in the Python "
                   "callback is swallowed by the Fortran loop)")
def test_bug_lsoda_hangs_and_ignores_signals(hang_outcomes):
    assert hang_outcomes["lsoda"] == 3


@pytest.mark.xfail(strict=True, reason="BUG: pipeline/simulate/run.py simulate: a state "
                   "made non-finite by a disturbance is never checked; the failure is "
                   "reported as the integrator's next error (CV_FIRST_RHSFUNC_ERR) instead "
                   "of 'non-finite state' at the disturbance time with the state")
def test_bug_non_finite_state_after_disturbance_is_named(workdir):
    spec = pendulum(disturbances=[{"t": 0.2, "state": "x_dot", "impulse": 1.0e308},
                                  {"t": 0.2, "state": "x_dot", "impulse": 1.0e308}])
    traj = _api_outcome(spec, workdir)
    assert traj.failure["message"] == "non-finite state"
    assert traj.failure["t"] == pytest.approx(0.2)


@pytest.mark.xfail(strict=True, reason="BUG: pipeline/simulate/initial.py project_initial: "
                   "numpy's LinAlgError (lstsq on an overflowing residual) escapes "
                   "simulate() instead of SimulationFailure (the runner converts it, the "
                   "API does not); the same from run.py _apply_disturbances for a "
                   "consistent disturbance loses the partial trajectory")
def test_bug_projection_linalg_error_is_a_simulation_failure(workdir):
    spec = pendulum(initial={"q": {"x": 1.0e300, "y": 0.0}})
    with pytest.raises(SimulationFailure):
        _api_outcome(spec, workdir)
