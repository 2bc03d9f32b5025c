"""Simulations of the model at build time, for planners (same initial state and
tolerances as the experiment), and the state columns they read."""

from __future__ import annotations

import numpy as np

_CACHE: dict = {}  # closed loops, probes and designs, per process


def simulate_design_run(context: dict, controller, t_end: float, dt: float,
                        values: dict | None = None, solver: dict | None = None):
    """Simulate the model under ``controller`` at build time: (t, X, state names, loop).

    Same initial state as the experiment (the model's defaults and the spec's
    initial.q), the spec's tolerances; ``values`` overrides controller parameters.
    """
    from dde.simulate.closed_loop import close_loop
    from dde.simulate.initial import initial_state
    from dde.simulate.integrators import SolverOptions, integrate_segment

    fos, params, spec = context["fos"], context["params"], context.get("spec")
    loop_key = ("loop", id(fos), controller.structure())
    loop = _CACHE.get(loop_key)
    if loop is None:
        loop = _CACHE[loop_key] = close_loop(fos, controller)
    s = fos.eom.system
    q0 = dict(context["model"].initial(params)) if context["model"].initial else {}
    qd0 = {}
    if spec is not None:
        q0.update(spec.initial.q)
        qd0.update(spec.initial.qdot)
    coords = s.coordinate_names
    p_sys = np.array([params[n] for n in s.parameter_names])
    x0 = initial_state(fos, np.array([q0.get(c, 0.0) for c in coords]),
                       np.array([qd0.get(c, 0.0) for c in coords]), p_sys)
    x0 = np.concatenate([x0, np.zeros(loop.x.numel() - x0.size)])
    cp = {**controller.parameters(), **(values or {})}
    p = np.array([params[n] if n in params else cp[n] for n in loop.param_names])
    grid = np.linspace(0.0, t_end, int(round(t_end / dt)) + 1)
    sv = solver or {}
    if spec is not None:
        sv = {"rtol": spec.solver.rtol, "atol": spec.solver.atol, **sv}
    # CasADi's VM: this model's Jacobian is far above the engine's COMPILE_MAX, and the
    # "auto" test would build the whole (t, x, p) Jacobian (~5 s) only to find that out
    opts = SolverOptions("cvodes_bdf", sv.get("rtol", 1e-8), sv.get("atol", 1e-10),
                         controller.max_step(values), compile="never")  # the law as run
    X, stats = integrate_segment(loop, x0, grid, p, opts)
    return grid, X, list(fos.state_names), stats


def _columns(X, names, *cols):
    return [X[:, names.index(c)] for c in cols]


def centre_path(X, names, params: dict) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal position of the axle centre P_c,1 (5.23) along a state history."""
    from dde.models.rough_terrain_vehicle import centre_xy

    q = dict(zip(("x1", "y1", "delta1", "theta", "beta", "r1"),
                 _columns(X, names, "x1", "y1", "delta1", "theta", "beta", "r1"), strict=True))
    return centre_xy(q, params["l"])
