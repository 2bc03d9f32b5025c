"""The control tools from Python (``dde.linearize``, ``dde.controllability``,
``dde.lqr_design``): the linearization of a spec's formulated system, A(t) and B(t)
along a nominal or a finished run, its controllability over time and LQR gains — the
library of ``dde linearize`` and ``dde controllability`` (thesis 3.27–3.49), returning
documented objects. Names follow python-control where it has them (``lqr`` returns
``K, S, E``; ``ctrb``).

    import dde

    lin = dde.linearize("experiments/fig-5.14-simplified3d-line.yaml")  # along the nominal
    lin.t.shape, lin.A.shape, lin.B.shape          # (n,), (n, nx, nx), (n, nx, nu)
    report = dde.controllability(lin)              # rank of [B, AB, ...] over time
    design = dde.lqr_design(lin, Q={"default": 1.0}, R={"default": 0.1})
    design.K                                       # (n, nu, nx) frozen-time gains

    eq = dde.linearize({"name": "p", "model": {"name": "pendulum"}},
                       at={"x": 0.6, "y": -0.8})   # about an equilibrium: one point
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dde.errors import SpecError

__all__ = ["ControllabilityReport", "LQRDesign", "Linearization", "controllability",
           "linearize", "lqr_design"]


@dataclass
class Linearization:
    """ẋ ≈ A(t) (x − x̄(t)) + B(t) (u − ū(t)): the formulated system (thesis 3.27–3.31,
    3.35–3.36) linearized at ``len(t)`` points.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Times [s] of the points (``[0.0]`` for an equilibrium).
    A : ndarray, shape (n, nx, nx)
        ∂f/∂x at each point (CasADi's AD of the integrated right-hand side).
    B : ndarray, shape (n, nx, nu)
        ∂f/∂u at each point.
    x, u : ndarray, shapes (n, nx), (n, nu)
        The points x̄(t), ū(t) (the nominal, the run's samples, or the equilibrium).
    state_names, input_names, state_units, input_units : list of str
        Rows/columns of A and B, and their units.
    source : str
        ``"equilibrium"``, ``"nominal"`` (an lqr controller's nominal trajectory) or
        ``"trajectory"`` (the samples of a finished run).
    residual : ndarray, shape (n,)
        How far each point is from satisfying the model there (the static residual of an
        equilibrium; 0 where not computed).
    """

    t: np.ndarray
    A: np.ndarray
    B: np.ndarray
    x: np.ndarray
    u: np.ndarray
    state_names: list[str]
    input_names: list[str]
    state_units: list[str] = field(default_factory=list)
    input_units: list[str] = field(default_factory=list)
    source: str = "equilibrium"
    residual: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.t)

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) at time ``t``, linearly interpolated between the points (held beyond)."""
        if len(self.t) == 1:
            return self.A[0], self.B[0]
        k = int(np.clip(np.searchsorted(self.t, t) - 1, 0, len(self.t) - 2))
        w = float(np.clip((t - self.t[k]) / (self.t[k + 1] - self.t[k]), 0.0, 1.0))
        return ((1 - w) * self.A[k] + w * self.A[k + 1],
                (1 - w) * self.B[k] + w * self.B[k + 1])

    def eigenvalues(self, k: int = 0) -> np.ndarray:
        """Eigenvalues of A at point ``k``, sorted by real then imaginary part [1/s]."""
        ev = np.linalg.eigvals(self.A[k])
        return ev[np.lexsort((ev.imag, ev.real))]


@dataclass
class ControllabilityReport:
    """The controllability of a :class:`Linearization` at its points (thesis 3.37–3.42).

    Attributes
    ----------
    t : ndarray, shape (n,)
        Times [s].
    rank : ndarray of int, shape (n,)
        Dimension of the controllable subspace at each time (``method``'s rank).
    naive_rank : ndarray of int, shape (n,)
        numpy's ``matrix_rank`` of [B, AB, …] (for comparison: often wrong).
    n : int
        Number of states.
    reports : list of :class:`dde.control.controllability.RankReport`
        The full report at each time (singular values, decision values, blocks).
    method : str
        ``staircase`` (default), ``pbh``, ``svd`` or ``scaled``.
    """

    t: np.ndarray
    rank: np.ndarray
    naive_rank: np.ndarray
    n: int
    reports: list
    method: str
    _lin: Linearization | None = field(default=None, repr=False)

    @property
    def controllable(self) -> np.ndarray:
        """True where the system is fully controllable (rank == n)."""
        return self.rank == self.n

    def decomposition(self, k: int = 0, **kwargs):
        """The Kalman decomposition (3.38–3.41) at point ``k``
        (:class:`dde.control.controllability.KalmanDecomposition`: the controllable
        subsystem, the uncontrollable directions by state name, ``lqr``)."""
        from dde.control.controllability import kalman_decomposition

        lin = self._lin
        return kalman_decomposition(lin.A[k], lin.B[k], state_names=lin.state_names, **kwargs)


@dataclass
class LQRDesign:
    """LQR gains u = ū − K (x − x̄) at the points of a :class:`Linearization`
    (thesis 3.44–3.49): on the controllable subsystem at each point, lifted back (zero
    gain on the uncontrollable directions), the thesis' frozen-time method along a
    nominal.

    Attributes
    ----------
    t : ndarray, shape (n,)
    K : ndarray, shape (n, nu, nx)
        The gains (rows: inputs; columns: states).
    Q, R : ndarray
        The weights used, (nx, nx) and (nu, nu).
    controllable_dimension : ndarray of int, shape (n,)
    closed_loop_eigenvalues : list of ndarray
        Eigenvalues of A − B K at each point [1/s] (frozen time: a diagnostic; frozen
        stability does not imply stability of a time-varying loop).
    state_names, input_names : list of str
    """

    t: np.ndarray
    K: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    controllable_dimension: np.ndarray
    closed_loop_eigenvalues: list
    state_names: list[str]
    input_names: list[str]

    def gain(self, t: float) -> np.ndarray:
        """K at time ``t`` (linear interpolation, held beyond the ends)."""
        if len(self.t) == 1:
            return self.K[0]
        return np.stack([np.interp(t, self.t, self.K[:, i, j]) for i in range(self.K.shape[1])
                         for j in range(self.K.shape[2])]).reshape(self.K.shape[1:])


# --------------------------------------------------------------------------- linearize


def _raw_spec(spec) -> dict:
    from dde.run.api import _raw

    if isinstance(spec, str) and not spec.endswith((".yaml", ".yml")) and ":" not in spec \
            and not Path(spec).exists():
        return {"name": f"linearize-{spec}", "model": {"name": spec}}  # a model name
    return _raw(spec, None)


def _spec_folder(spec) -> Path | None:
    from dde.run.api import _spec_folder as folder

    return folder(spec) if isinstance(spec, str | Path) and (
        str(spec).endswith((".yaml", ".yml")) or ":" in str(spec)) else None


def linearize(spec: Any, *, at: Mapping[str, float] | None = None,
              params: Mapping[str, float] | None = None, formulation: str | None = None,
              along: str | None = None, every: int = 1) -> Linearization:
    """The linearization of a spec's formulated system.

    Parameters
    ----------
    spec : path, ``thesis:NAME``, mapping, :class:`~dde.run.api.Result`, or a model name
        What to linearize. A finished run (a :class:`~dde.run.api.Result` or its folder,
        or ``along="trajectory"``) is linearized along its samples; a spec whose
        controller is ``lqr`` along its nominal (``along="nominal"``, the default for
        such a spec); any other spec, or a model name, about an equilibrium.
    at : mapping, optional
        The equilibrium's coordinates (``{"x": 0.6, "y": -0.8}``; default: the spec's initial
        values), projected onto the constraints; ū holds them.
    params : mapping, optional
        Model parameter values (``model.params``).
    formulation : str, optional
        The formulation linearized (default: the spec's or the model's).
    along : ``"equilibrium"``, ``"nominal"`` or ``"trajectory"``, optional
    every : int
        Keep every ``every``-th point of a nominal or a trajectory.

    Returns
    -------
    Linearization
    """
    from dde.run.api import Result, load_result

    if every < 1:
        raise SpecError("every", "must be an integer >= 1", every)
    if isinstance(spec, Result) or (isinstance(spec, str | Path) and
                                    (Path(spec) / "run.json").is_file()):
        result = spec if isinstance(spec, Result) else load_result(spec)
        return _along_trajectory(result, every)
    raw = _raw_spec(spec)
    if params:
        raw = {**raw, "model": {**raw.get("model", {}),
                                "params": {**(raw.get("model", {}).get("params") or {}),
                                           **params}}}
    if formulation:
        raw = {**raw, "formulation": {**(raw.get("formulation") or {}), "method": formulation}}
    controller = raw.get("controller") if isinstance(raw.get("controller"), dict) else {}
    if along is None:
        along = "nominal" if controller.get("type") == "lqr" and at is None else "equilibrium"
    if along == "nominal":
        return _along_nominal(raw, _spec_folder(spec), every)
    if along == "trajectory":
        from dde.run.api import run

        return _along_trajectory(run(raw, recording=False), every)
    if along != "equilibrium":
        raise SpecError("along", "one of equilibrium, nominal, trajectory", along)
    return _equilibrium(raw, dict(at or {}), _spec_folder(spec))


def equilibrium_linearization(raw: dict, at: Mapping[str, float],
                              base_dir: Path | None = None):
    """(Linearization, the built experiment, the projected coordinates q̄) of ``raw``'s
    model about the equilibrium with coordinates ``at`` (the rest: the spec's initial
    values; projected onto the constraints); the inputs ū that hold it are the static
    solution (:func:`dde.control.nominal.nominal_from_coordinates`). ``dde linearize``'s
    engine."""
    from dde.control.linearize import Linearizer
    from dde.control.nominal import nominal_from_coordinates
    from dde.run.assemble import build
    from dde.simulate.initial import project_initial

    raw = {"horizon": {"t_end": 1.0}, **raw,
           "initial": {**(raw.get("initial") or {}),
                       "q": {**((raw.get("initial") or {}).get("q") or {}), **at}},
           "solver": {**(raw.get("solver") or {}), "compile": "never"},
           "outputs": {**(raw.get("outputs") or {}), "rerun": False}}
    raw.pop("controller", None)
    raw.pop("sweep", None)
    raw.pop("optimize", None)
    b = build(raw, base_dir)
    exp = b.experiment
    fos = exp.fos
    if fos.kind != "ode":
        raise SpecError("formulation", "cannot linearize the implicit gear formulation",
                        fos.formulation)
    s = fos.eom.system
    coords = s.coordinate_names
    p_sys = np.array([exp.params[n] for n in s.parameter_names])
    q = np.array([exp.q0.get(c, 0.0) for c in coords])
    q, _ = project_initial(fos, q, np.zeros(len(coords)), p_sys)
    zero = np.zeros((1, len(coords)))
    p = np.array([exp.params[n] for n in fos.parameter_names])
    nom = nominal_from_coordinates(fos, np.zeros(1), q[None, :], zero, zero, p)
    x, u = nom.X[0], nom.U[0]
    A, B = Linearizer(fos).at(x, u, p)
    lin = Linearization(np.zeros(1), A[None], B[None], x[None], u[None],
                        list(fos.state_names), list(fos.input_names),
                        _state_units(exp), _input_units(exp), "equilibrium",
                        np.asarray(nom.residual[:1], float))
    return lin, exp, q


def _equilibrium(raw: dict, at: dict, base_dir: Path | None) -> Linearization:
    return equilibrium_linearization(raw, at, base_dir)[0]


def _state_units(exp) -> list[str]:
    units = getattr(exp.fos, "state_units", None)
    return list(units) if units else []


def _input_units(exp) -> list[str]:
    from dde.simulate.run import output_units

    return list(output_units(exp.fos, [])["input"])


def _along_nominal(raw: dict, base_dir: Path | None, every: int) -> Linearization:
    from dde.run.assemble import build

    controller = raw.get("controller") if isinstance(raw.get("controller"), dict) else {}
    if controller.get("type") != "lqr":
        raise SpecError("controller", "a nominal needs controller type lqr (with a reference "
                        "or an equilibrium)", controller.get("type"))
    # the nominal and its linearization are what is wanted: one gain, not a schedule
    raw = {**raw, "controller": {**controller, "flavour": "constant"}}
    b = build(raw, base_dir)
    ctrl = b.experiment.controller
    if not hasattr(ctrl, "A_seq"):
        raise SpecError("controller", "has no nominal trajectory (type lqr with a reference)")
    keep = slice(None, None, every)
    nom = ctrl.nominal
    return Linearization(np.asarray(ctrl.t_grid, float)[keep],
                         np.asarray(ctrl.A_seq, float)[keep],
                         np.asarray(ctrl.B_seq, float)[keep],
                         np.asarray(nom.X, float)[keep], np.asarray(nom.U, float)[keep],
                         list(b.experiment.fos.state_names),
                         list(b.experiment.fos.input_names), _state_units(b.experiment),
                         _input_units(b.experiment), "nominal",
                         np.asarray(getattr(nom, "residual", np.zeros(len(nom.X))),
                                    float)[keep])


def _rebuild(spec: dict, base_dir: Path, build):
    """The experiment of a result's resolved spec. A resolved spec names every default,
    also a formulation's gain the formulation does not use for this model (the
    validator refuses it when it is written out: ``lambda_dot`` records ``gamma`` for a
    model without velocity constraints); such a key is dropped, since by the validator's
    word it changes nothing."""
    spec = {**spec, "formulation": dict(spec.get("formulation") or {})}
    for _ in range(4):
        try:
            return build(spec, base_dir)
        except SpecError as exc:
            where = str(getattr(exc, "path", "") or "")
            key = where.removeprefix("formulation.")
            if not where.startswith("formulation.") or key not in spec["formulation"]:
                raise
            spec["formulation"].pop(key)
    return build(spec, base_dir)


def _along_trajectory(result, every: int) -> Linearization:
    from dde.control.linearize import Linearizer
    from dde.run.assemble import build

    spec = dict(result.spec)
    spec.pop("sweep", None)
    spec.pop("optimize", None)
    spec["solver"] = {**(spec.get("solver") or {}), "compile": "never"}
    b = _rebuild(spec, result.path, build)
    fos = b.experiment.fos
    traj = result.trajectory()
    names = list(fos.state_names)
    if list(traj.state_names) != names:
        raise SpecError("trajectory", "its states are not the formulation's",
                        traj.state_names)
    X = np.asarray(traj.state, float)[::every]
    U = np.asarray(traj.inputs, float)[::every]
    if U.shape[1] != fos.nu:
        U = np.zeros((len(X), fos.nu))
    p = np.array([b.experiment.params[n] for n in fos.parameter_names])
    _, A, B = Linearizer(fos).along(X, U, p)
    return Linearization(np.asarray(traj.t, float)[::every], A, B, X, U, names,
                         list(fos.input_names), list(traj.state_units),
                         list(traj.input_units), "trajectory", np.zeros(len(X)))


# --------------------------------------------------------------------------- analysis


def _as_linearization(lin) -> Linearization:
    if isinstance(lin, Linearization):
        return lin
    if isinstance(lin, tuple) and len(lin) == 2:  # (A, B)
        A, B = (np.atleast_2d(np.asarray(m, float)) for m in lin)
        B = B.reshape(A.shape[0], -1)
        n, m = A.shape[0], B.shape[1]
        return Linearization(np.zeros(1), A[None], B[None], np.zeros((1, n)),
                             np.zeros((1, m)), [f"x{i}" for i in range(n)],
                             [f"u{i}" for i in range(m)], source="matrices")
    return linearize(lin)


def controllability(lin: Linearization | tuple | Any, *, method: str = "staircase",
                    tol: float | None = None) -> ControllabilityReport:
    """The controllability of ``lin`` (a :class:`Linearization`, an ``(A, B)`` pair, or
    anything :func:`linearize` takes) at each of its points: the rank of the
    controllability matrix (3.37) decided by ``method`` (``staircase``: backward stable;
    ``pbh``, ``svd``, ``scaled``), beside numpy's naive rank."""
    from dde.control.controllability import controllability_rank

    lin = _as_linearization(lin)
    reports = []
    for A, B in zip(lin.A, lin.B, strict=True):
        try:
            reports.append(controllability_rank(A, B, method=method, tol=tol))
        except ValueError as exc:
            raise SpecError("method", str(exc), method) from None
    return ControllabilityReport(
        np.asarray(lin.t), np.array([r.rank for r in reports], dtype=int),
        np.array([r.naive_rank for r in reports], dtype=int), lin.A.shape[1], reports,
        method, lin)


def _weights(w, names: Sequence[str], what: str) -> np.ndarray:
    if isinstance(w, Mapping):
        from dde.controllers.lqr import weight_matrix

        return weight_matrix({"default": 1.0, **w}, list(names), what)
    m = np.atleast_2d(np.asarray(w, float))
    if m.shape == (1, 1) and len(names) != 1:
        return float(m[0, 0]) * np.eye(len(names))
    if m.shape[0] == 1 and m.shape[1] == len(names):
        return np.diag(m[0])
    return m


def lqr_design(lin: Linearization | tuple | Any, Q: Any = None, R: Any = None
               ) -> LQRDesign:
    """LQR gains at each point of ``lin`` on its controllable subsystem (the Kalman
    decomposition, 3.38–3.42; plain ARE where fully controllable): ``Q`` and ``R`` as
    matrices, diagonals, scalars or ``{state name: weight, "default": w}`` mappings
    (default 1). Returns an :class:`LQRDesign` (``K`` of shape (n, nu, nx))."""
    from dde.control.tvlqr import frozen_lqr_gains

    lin = _as_linearization(lin)
    nu = lin.B.shape[2]
    if nu == 0:
        raise SpecError("inputs", "the system has no inputs: nothing to design")
    Qm = _weights({} if Q is None else Q, lin.state_names, "Q")
    Rm = _weights({} if R is None else R, lin.input_names, "R")
    if len(lin.t) == 1:
        from dde.control.controllability import kalman_decomposition

        dec = kalman_decomposition(lin.A[0], lin.B[0], state_names=lin.state_names)
        try:
            K = dec.lqr(Qm, Rm)
        except ValueError as exc:
            raise SpecError("Q", str(exc)) from None
        K = np.asarray(K[0] if isinstance(K, tuple) else K, float)[None]
        c = np.array([dec.c])
    else:
        t = np.asarray(lin.t, float)
        if np.any(np.diff(t) <= 0):  # repeated sample times of a run: keep the first
            keep = np.concatenate([[True], np.diff(t) > 0])
            lin = Linearization(t[keep], lin.A[keep], lin.B[keep], lin.x[keep], lin.u[keep],
                                lin.state_names, lin.input_names, lin.state_units,
                                lin.input_units, lin.source)
        try:
            res = frozen_lqr_gains(lin.t, lin.A, lin.B, Qm, Rm, state_names=lin.state_names)
        except ValueError as exc:
            raise SpecError("Q", str(exc)) from None
        K, c = np.asarray(res.K, float), np.asarray(res.c, int)
    cl = [np.linalg.eigvals(A - B @ k) for A, B, k in zip(lin.A, lin.B, K, strict=True)]
    return LQRDesign(np.asarray(lin.t), K, Qm, Rm, c, cl, list(lin.state_names),
                     list(lin.input_names))
