"""A simulation's failures as values: what :func:`simulate_reporting` returns or raises
instead of a traceback (docs/reliability.md).

- An initial state that cannot be made consistent (the projection onto the constraints
  does not converge, a singular model) gives a one-sample trajectory at t = 0 with
  ``complete = false`` and the diagnosis in ``failure`` — the partial result a failed
  run keeps — or, where even that sample cannot be evaluated, the
  :class:`~dde.errors.SimulationFailure` itself.
- Linear-algebra and floating-point errors inside the integration become
  :class:`~dde.errors.SimulationFailure` (exit 3), never an internal error.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from dde.errors import SimulationFailure
from dde.simulate.experiment import Experiment
from dde.simulate.trajectory import Trajectory

# errors of numerical linear algebra and floating point inside the simulation are
# numerical failures (exit code 3), not internal errors
NUMERICAL = (ArithmeticError, np.linalg.LinAlgError)  # FloatingPointError, OverflowError, ...


def simulate_reporting(exp: Experiment, progress: Callable[[float], None] | None = None,
                       sink=None) -> Trajectory:
    """``simulate(exp, progress, sink)``, with its failures as values (see the module
    docstring); ``sink``: where the samples stream to (a
    :class:`~dde.io.stream.TrajectoryStream`), None to keep them in memory."""
    from dde.simulate.run import initial_vector, simulate

    try:
        initial_vector(exp)
    except (SimulationFailure, *NUMERICAL) as exc:
        if not isinstance(exc, SimulationFailure):
            exc = SimulationFailure(f"initial state: {type(exc).__name__}: {exc}",
                                    {"stage": "initial state"})
        traj = initial_failure(exp, exc)
        if traj is None:
            raise exc from None
        return traj
    try:
        return simulate(exp, progress=progress, sink=sink)
    except NUMERICAL as exc:
        raise SimulationFailure(
            f"numerical error during the simulation: {type(exc).__name__}: {exc}",
            {"message": f"{type(exc).__name__}: {exc}"}) from None


def initial_failure(exp: Experiment, exc: SimulationFailure) -> Trajectory | None:
    """The one-sample trajectory at t = 0 of an initial state that could not be made
    consistent (the state as given, unprojected), or None when it cannot be evaluated."""
    from dde.simulate.initial import initial_state
    from dde.simulate.run import evaluate_outputs

    fos = exp.fos
    coords = fos.eom.system.coordinate_names
    try:
        q0 = np.array([exp.q0.get(c, 0.0) for c in coords], float)
        qd0 = np.array([exp.qd0.get(c, 0.0) for c in coords], float)
        p = exp.param_vector()
        x0 = initial_state(fos, q0, qd0, fos.system_vector(p), exp.lambda0, False)
        x = np.concatenate([x0, np.zeros(2)])[None, :]
        traj = evaluate_outputs(exp, np.array([0.0]), x, p)
    except Exception:  # noqa: BLE001 - the original failure is what gets reported
        return None
    traj.complete = False
    traj.failure = {"message": str(exc), "t": 0.0, "stage": "initial state",
                    **exc.diagnostics,
                    "state": dict(zip(fos.state_names, x0.tolist(), strict=False))}
    traj.stats = {"nsteps": 0, "nfev": 0, "wall_s": 0.0, "solver": exp.solver.method}
    return traj
