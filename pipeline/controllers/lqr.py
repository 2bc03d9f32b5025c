"""LQR tracking along a nominal trajectory (thesis 3.2, 5.3.2).

    u = ū(t) − K(t) (x − x̄(t))

The nominal (x̄, ū) comes from a planar reference and the model's constraints
and dynamics (3.54–3.55), or, beyond the thesis, is an equilibrium (``equilibrium: {q:
{...}}``: the coordinates at rest, projected onto the constraints, and the inputs that
hold them; any model, docs/models-in-yaml.md); A(t), B(t) from AD of the formulation
(3.35–3.36);
the gain schedule K(t) from one of three flavours:

- ``constant``: one LQR gain at t = 0 (time-invariant design);
- ``frozen``: the thesis' method — at every grid time the algebraic Riccati
  equation re-solved on the controllable subsystem of the Kalman decomposition
  and lifted back, K = [K̃, 0] P⁻¹ (3.38–3.42); frozen-time LQR, not 3.47;
- ``riccati``: true time-varying LQR from the Riccati differential equation 3.47
  integrated backwards (as Drake's FiniteHorizonLinearQuadraticRegulator).

Spec::

    controller:
      type: lqr
      flavour: frozen            # constant | frozen | riccati
      reference: {type: dubins, start: [0, 0, 0], goal: [10, 10, 0], radius: 3, speed: 1}
      # beyond the thesis: blend: 1.0 (C² curvature at the joins), point: contact_midpoint
      Q: {x1: 100, y1: 100, default: 1}   # diagonal by state name (default for the rest)
      R: {default: 1}                      # or full matrices as lists of lists
      exclude: [lambda_1, lambda_2]        # states left out of the design (zero gain)
      gain_dt: 0.05                        # gain/nominal grid spacing [s]
      feedforward: true                    # add ū(t)
      linear_prediction: true              # also integrate the linearized closed loop
      interpolation: linear                # or bspline: smooth tables, fewer solver steps
"""

from __future__ import annotations

import hashlib
from typing import Any

import casadi as ca
import numpy as np

from dde.config import (
    ComponentConfig,
    boolean,
    choice,
    mapping,
    names,
    param,
    positive,
    typed,
)
from dde.control.controllability import kalman_decomposition
from dde.control.design_cache import cached
from dde.control.linearize import Linearizer
from dde.control.nominal import nominal_along_reference
from dde.control.reference import reference_from_spec
from dde.control.tvlqr import frozen_lqr_gains, riccati_tvlqr_gains
from dde.controllers.base import Controller, register_controller
from dde.errors import SpecError

FLAVOURS = ("constant", "frozen", "riccati")


# the design's code (and its imports: lqr, controllability): part of the cache key
DESIGN_MODULES = ("dde.control.tvlqr",)


def weight_matrix(spec, names: list[str], path: str) -> np.ndarray:
    """Diagonal weights keyed by name (``default`` for the rest) or a full matrix."""
    n = len(names)
    if isinstance(spec, list):
        W = np.asarray(spec, float)
        if W.shape != (n, n) or not np.all(np.isfinite(W)):
            raise SpecError(path, f"must be a {n}×{n} matrix (rows: {names})", spec)
        return W
    if not isinstance(spec, dict):
        raise SpecError(path, "must map names to weights or be a matrix", spec)
    default = spec.get("default", 0.0)
    d = np.full(n, float(default))
    for k, v in spec.items():
        if k == "default":
            continue
        if k not in names:
            raise SpecError(f"{path}.{k}", "unknown name", k, names)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or v < 0:
            raise SpecError(f"{path}.{k}", "must be a number ≥ 0", v)
        d[names.index(k)] = float(v)
    return np.diag(d)


def _weight_errors(spec, names: list[str], path: str) -> list[SpecError]:
    """Every unknown name and bad weight of a by-name weight section (a matrix is left
    to :func:`weight_matrix`)."""
    if not isinstance(spec, dict):
        return []
    return [SpecError(f"{path}.{k}", "unknown name", k, names) if k not in names
            else SpecError(f"{path}.{k}", "must be a number ≥ 0", v)
            for k, v in spec.items() if k != "default" and (
                k not in names or isinstance(v, bool) or not isinstance(v, (int, float))
                or v < 0)]


def _positive_definite(R: np.ndarray, value, path: str) -> None:
    if np.any(np.linalg.eigvalsh(R) <= 0):
        raise SpecError(path, "must be positive definite", value)


def _optional_positive(v, path: str):
    return None if v is None else positive(v, path)


class LQRTracking(Controller):
    """LQR tracking u = ū(t) − K(t)(x − x̄(t)) along a planar reference's nominal."""

    type_name = "lqr"
    equations = "3.37–3.49, 5.3.2"

    class Config(ComponentConfig):
        reference: typed(mapping) = param(None, "-", "planar reference: {type: line | circle | "
                                          "dubins, ...} (speed in m/s; dubins blend [m] and "
                                          "point: com | contact_midpoint, docs/extensions.md); "
                                          "this or equilibrium is required")
        equilibrium: typed(mapping) = param(
            None, "-", "instead of a reference: hold an equilibrium, {q: {coordinate: value}} "
            "(the others from the model's initial values; projected onto the constraints)")
        flavour: typed(choice, list(FLAVOURS)) = param(
            "frozen", "-", "constant (one gain at t = 0), frozen (the thesis' 5.3.2: ARE at "
            "every grid time) or riccati (the Riccati differential equation 3.47)")
        Q: Any = param({"default": 1.0}, "1/state unit²", "state weights: by state name "
                       "(default for the rest) or a full matrix")
        R: Any = param({"default": 1.0}, "1/input unit²", "input weights: by input name or a "
                       "full matrix (positive definite)")
        exclude: typed(names) = param([], "-", "states left out of the design (zero gain)")
        gain_dt: typed(positive) = param(0.05, "s", "spacing of the gain and nominal grid")
        feedforward: typed(boolean) = param(True, "-", "add the nominal input ū(t)")
        linear_prediction: typed(boolean) = param(
            False, "-", "also integrate the linearized closed loop (stored under /reference)")
        tol: typed(_optional_positive) = param(
            None, "-", "rank tolerance of the Kalman decomposition (default: robust choice)")
        interpolation: typed(choice, ["linear", "bspline"]) = param(
            "linear", "-", "interpolation of the gain and nominal tables")

    @classmethod
    def check_section(cls, spec: dict, path: str, names) -> list[SpecError]:
        """Q, R, exclude against the state and input names, and the reference section,
        every error; nothing linearized or designed."""
        errors = [*_weight_errors(spec.get("Q"), names.states, f"{path}.Q"),
                  *_weight_errors(spec.get("R"), names.inputs, f"{path}.R")]
        checks = []
        if not errors:
            checks.append(lambda: weight_matrix(spec.get("Q", {"default": 1.0}), names.states,
                                                f"{path}.Q"))
            checks.append(lambda: _positive_definite(weight_matrix(
                spec.get("R", {"default": 1.0}), names.inputs, f"{path}.R"), spec.get("R"),
                f"{path}.R"))
        if isinstance(spec.get("reference"), dict):
            checks.append(lambda: reference_from_spec(spec["reference"], np.array([0.0, 1.0]),
                                                      f"{path}.reference"))
        errors += _equilibrium_errors(spec, path, names.coordinates)
        for check in checks:
            try:
                check()
            except SpecError as exc:
                errors.append(exc)
            except (ValueError, TypeError, ArithmeticError):
                pass  # the constructor words what only the design can
        exclude = spec.get("exclude", []) or []
        errors += [SpecError(f"{path}.exclude", "unknown state", e, names.states)
                   for e in (exclude if isinstance(exclude, list) else [])
                   if e not in names.states]
        return errors

    def __init__(self, spec: dict, fos, path: str, context: dict):
        self.fos = fos
        entry, sp = context["model"], context["spec"]
        flavour = spec.get("flavour", "frozen")
        if flavour not in FLAVOURS:
            raise SpecError(f"{path}.flavour", "unknown flavour", flavour, FLAVOURS)
        if fos.kind != "ode":
            raise SpecError("formulation.method", "LQR needs an ODE formulation", fos.formulation)
        dt = spec.get("gain_dt", 0.05)
        if isinstance(dt, bool) or not isinstance(dt, (int, float)) or dt <= 0:
            raise SpecError(f"{path}.gain_dt", "must be > 0", dt)
        t_end = sp.horizon.t_end
        tg = np.linspace(0.0, t_end, int(np.ceil(t_end / dt)) + 1)
        if ("reference" in spec) == ("equilibrium" in spec):
            raise SpecError(f"{path}.reference", "give a reference (a planar path to track) "
                            "or an equilibrium to hold, not both" if "reference" in spec
                            else "is required (or an equilibrium to hold)")
        params = context["params"]
        p = np.array([params[n] for n in fos.parameter_names], float)
        if "equilibrium" in spec:
            errors = _equilibrium_errors(spec, path, fos.eom.system.coordinate_names)
            if errors:
                raise errors[0]
            self.ref = None
            nom = _equilibrium_nominal(fos, entry, spec["equilibrium"], tg, p, params, path)
        else:
            self.ref = reference_from_spec(spec["reference"], tg, f"{path}.reference")
            try:
                nom = nominal_along_reference(fos, entry, self.ref, p, params)
            except ValueError as exc:
                raise SpecError("model.name", str(exc), entry.name) from None
        self.nominal = nom
        names = fos.state_names
        Q = weight_matrix(spec.get("Q", {"default": 1.0}), names, f"{path}.Q")
        R = weight_matrix(spec.get("R", {"default": 1.0}), fos.input_names, f"{path}.R")
        if np.any(np.linalg.eigvalsh(R) <= 0):
            raise SpecError(f"{path}.R", "must be positive definite", spec.get("R"))
        exclude = spec.get("exclude", []) or []
        for e in exclude:
            if e not in names:
                raise SpecError(f"{path}.exclude", "unknown state", e, names)
        tol = spec.get("tol")
        _, A, B = Linearizer(fos).along(nom.X, nom.U, p)
        self.A_seq, self.B_seq = A, B
        # the gains are a deterministic function of these arrays: cached by content
        # (dde.control.design_cache; bit for bit what the design computes)
        inputs = {"t": tg, "A": A, "B": B, "Q": Q, "R": R, "tol": np.nan if tol is None
                  else float(tol), "exclude": np.array([names.index(e) for e in exclude],
                                                       int)}
        if flavour == "riccati":
            out, _ = cached("riccati-lqr", inputs, lambda: {"K": riccati_tvlqr_gains(
                tg, A, B, Q, R, exclude=exclude or None, state_names=names, tol=tol).K},
                            DESIGN_MODULES)
            K = out["K"]
            self.controllable_dim = None
        elif flavour == "frozen":
            def frozen():
                g = frozen_lqr_gains(tg, A, B, Q, R, decompose=True, tol=tol,
                                     exclude=exclude or None, state_names=names)
                return {"K": g.K, "c": np.asarray(g.c)}

            out, _ = cached("frozen-lqr", inputs, frozen, DESIGN_MODULES)
            K = out["K"]
            self.controllable_dim = np.asarray(out["c"])
        else:
            dec = kalman_decomposition(A[0], B[0], tol=tol, exclude=exclude or None,
                                       state_names=names)
            K0 = dec.lqr(Q, R)
            K0 = K0[0] if isinstance(K0, tuple) else K0
            K = np.repeat(np.asarray(K0)[None], len(tg), axis=0)
            self.controllable_dim = np.full(len(tg), dec.c)
        self.t_grid, self.K = tg, np.asarray(K, float)
        self.flavour = flavour
        self.feedforward = bool(spec.get("feedforward", True))
        self.interpolation = spec.get("interpolation", "linear")
        if self.interpolation not in ("linear", "bspline"):
            raise SpecError(f"{path}.interpolation", "unknown interpolation",
                            self.interpolation, ["linear", "bspline"])
        self.linear = None
        if spec.get("linear_prediction", False):
            self.linear = self._linear_prediction(context, p)
        h = hashlib.sha256()
        for arr in (tg, nom.X, nom.U, self.K):
            h.update(np.ascontiguousarray(arr).tobytes())
        self._hash = h.hexdigest()[:16] + str(self.feedforward) + self.interpolation

    # ---- tables as CasADi interpolants (callable inside SX expressions) -------------
    def _interp(self, name: str, table: np.ndarray):
        tab = np.asarray(table, float).reshape(len(self.t_grid), -1)
        return ca.interpolant(name, self.interpolation, [self.t_grid],
                              tab.ravel(order="C").tolist())

    def parameters(self) -> dict[str, float]:
        return {}

    def _shape(self) -> str:
        return self._hash

    def expression(self, t, fos, p):
        xbar = self._interp("xbar", self.nominal.X)(t)
        ubar = self._interp("ubar", self.nominal.U)(t)
        Kt = self._interp("gain", self.K.reshape(len(self.t_grid), -1))(t)
        K = ca.reshape(Kt, fos.nx, fos.nu).T  # row-major (nu × nx) table
        u = -K @ (fos.x - xbar)
        return u + ubar if self.feedforward else u

    def reference(self, t, fos, p):
        out = {}
        coords = fos.eom.system.coordinate_names
        xbar = self._interp("xbar_ref", self.nominal.X)(t)
        for i, c in enumerate(coords):
            out[f"{c}_desired"] = xbar[i]
        for name, arr in (() if self.ref is None else (
                ("x", self.ref.x), ("y", self.ref.y), ("theta", self.ref.psi))):
            if name not in coords:
                out[f"{name}_desired"] = self._interp(f"path_{name}", arr)(t)
        ubar = self._interp("ubar_ref", self.nominal.U)(t)
        for j, u in enumerate(fos.input_names):
            out[f"{u}_nominal"] = ubar[j]
        # the path itself, for the tracking metrics (control/tracking.py)
        if self.ref is not None and self.ref.smooth:
            for name, arr in (("x", self.ref.x), ("y", self.ref.y), ("theta", self.ref.psi),
                              ("kappa", self.ref.kappa)):
                out[f"path_{name}"] = self._interp(f"path_ref_{name}", arr)(t)
            out["path_contact_midpoint"] = ca.SX(float(self.ref.point == "contact_midpoint"))
            if self.ref.arrival is not None:
                out["path_arrival"] = ca.SX(self.ref.arrival)
                for i, name in enumerate(("x", "y", "theta")):
                    out[f"path_goal_{name}"] = ca.SX(float(self.ref.goal[i]))
                out["path_goal_miss"] = ca.SX(self.ref.goal_miss)
        if self.linear is not None:
            for i, c in enumerate(fos.state_names[: 2 * len(coords)]):
                out[f"linear_{c}"] = self._interp(f"lin_{i}", self.linear[:, i])(t)
            for j, u in enumerate(fos.input_names):
                out[f"linear_{u}"] = self._interp(f"lin_u{j}", self.linear_u[:, j])(t)
        return out

    def _linear_prediction(self, context, p) -> np.ndarray:
        """x̄ + x̃ with x̃̇ = (A − B K) x̃ from the experiment's initial deviation (Fig. 3.5a)."""
        from scipy.integrate import solve_ivp

        from dde.simulate.initial import initial_state

        sp = context["spec"]
        coords = self.fos.eom.system.coordinate_names
        q0 = np.array([{**(context["model"].initial(context["params"])
                           if context["model"].initial else {}),
                        **sp.initial.q}.get(c, 0.0) for c in coords])
        qd0 = np.array([sp.initial.qdot.get(c, 0.0) for c in coords])
        p_sys = self.fos.system_vector(p)
        x0 = initial_state(self.fos, q0, qd0, p_sys, sp.initial.lambda_, sp.initial.consistent)
        tg, A, B, K = self.t_grid, self.A_seq, self.B_seq, self.K

        def f(t, xt):
            k = min(int(t / (tg[1] - tg[0])), len(tg) - 2)
            w = (t - tg[k]) / (tg[k + 1] - tg[k])
            Acl = (1 - w) * (A[k] - B[k] @ K[k]) + w * (A[k + 1] - B[k + 1] @ K[k + 1])
            return Acl @ xt

        sol = solve_ivp(f, (tg[0], tg[-1]), x0 - self.nominal.X[0], t_eval=tg, rtol=1e-8,
                        atol=1e-10)
        dx = sol.y.T
        if dx.shape[0] != len(tg):  # pragma: no cover - diverging linear model
            dx = np.vstack([dx, np.full((len(tg) - dx.shape[0], dx.shape[1]), np.nan)])
        du = -np.einsum("kij,kj->ki", K, dx)
        self.linear_u = self.nominal.U + du
        return self.nominal.X + dx


EQUILIBRIUM_TOL = 1e-9  # the static residual |[B Aᵀ][ū; λ̄] − g| of an equilibrium


def _equilibrium_errors(spec: dict, path: str, coordinates: list[str]) -> list[SpecError]:
    """The errors of an ``equilibrium: {q: {coordinate: value}}`` section."""
    eq = spec.get("equilibrium")
    if eq is None:
        return []
    where = f"{path}.equilibrium"
    if not isinstance(eq, dict):
        return [SpecError(where, "must be a mapping {q: {coordinate: value}}", eq)]
    out = [SpecError(f"{where}.{k}", "unknown key", k, ["q"]) for k in eq if k != "q"]
    q = eq.get("q", {}) or {}
    if not isinstance(q, dict):
        return [*out, SpecError(f"{where}.q", "must map coordinates to values", q)]
    for k, v in q.items():
        if k not in coordinates:
            out.append(SpecError(f"{where}.q.{k}", "unknown coordinate", k, coordinates))
        elif isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
            out.append(SpecError(f"{where}.q.{k}", "must be a finite number", v))
    return out


def _equilibrium_nominal(fos, entry, eq: dict, tg: np.ndarray, p: np.ndarray, params: dict,
                         path: str):
    """The constant nominal of an equilibrium: q̄ (the given coordinates, the model's
    initial values for the others, projected onto the constraints), q̇ = q̈ = 0, and the
    inputs and multipliers that hold it (least squares, control/nominal.py); a state no
    input holds is a SpecError."""
    from dde.control.nominal import nominal_from_coordinates
    from dde.simulate.initial import project_initial

    s = fos.eom.system
    coords = s.coordinate_names
    defaults = dict(entry.initial(params)) if entry.initial else {}
    q = np.array([float({**defaults, **(eq.get("q") or {})}.get(c, 0.0)) for c in coords])
    q, _ = project_initial(fos, q, np.zeros(len(coords)), fos.system_vector(p),
                           label="equilibrium")
    n = len(tg)
    Q = np.repeat(q[None, :], n, axis=0)
    zero = np.zeros_like(Q)
    nom = nominal_from_coordinates(fos, tg, Q, zero, zero, p)
    worst = float(np.max(nom.residual)) if n else 0.0
    scale = max(1.0, float(np.max(np.abs(nom.U)))) if nom.U.size else 1.0
    if worst > EQUILIBRIUM_TOL * scale:
        raise SpecError(f"{path}.equilibrium", f"not an equilibrium: no input holds it "
                        f"(static residual {worst:.3g}; the inputs {fos.input_names} cannot "
                        "balance the forces there)", eq)
    return nom


register_controller(LQRTracking)
