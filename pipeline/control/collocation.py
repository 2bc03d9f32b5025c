"""Direct collocation of an optimal-control problem, solved by IPOPT (through CasADi).

The horizon [t_start, T] (T fixed or a decision) is cut into a mesh of intervals
[t_k, t_k + h_k]. On each interval the state is the polynomial through its value at
the interval start and at ``degree`` collocation points (Gauss–Legendre or Radau IIA,
``casadi.collocation_points``); the dynamics hold at the collocation points and the
state is continuous at the mesh points. The decisions on interval k are the monomial
coefficients c_k of each decision signal w(t) = Σ_j c_kj s^j in the local time
s = (t − t_k)/h_k ∈ [0, 1] (degree 0: piecewise constant). Integral costs use the
collocation quadrature (exact for polynomials of degree 2·degree − 1 with Legendre
points, 2·degree − 2 with Radau points).

Two transcriptions of the dynamics (``Problem.transcription``):

- ``explicit``: the ODE ẋ = f(t, x, c, t0, h, p) at each collocation point;
- ``implicit``: a DAE F(t, x, ẋ, z, c, t0, h, p) = 0 with algebraic variables z (the
  multipliers of a constrained mechanical system, in mass-matrix form) as NLP variables
  at every collocation point, ẋ the derivative of the state polynomial there. A system
  whose explicit right-hand side holds a linear solve (the KKT solve of
  [[M, −Aᵀ], [A, 0]]) then has only short, sparse rows.

Either way the NLP is built from a few *blocks*, each a small SX function of its own
variables (one mesh interval: its states, algebraic variables, coefficients and the
next mesh state; the join of two intervals' signals; the terminal state), mapped over
its copies (``Function.map``, on ``Problem.threads`` threads). IPOPT's derivatives are
those of the blocks: each block's sparse Jacobian and the Hessian of its Lagrangian are
derived once, symbolically, evaluated per copy and scattered into the NLP's sparse
matrices by a constant assembly matrix (``grad_f``, ``jac_g`` and ``hess_lag`` given to
``nlpsol``), so an evaluation costs the mesh size times one block's derivatives —
never a directional sweep of the whole NLP per colour of its Jacobian.

Accuracy: at the mesh points Legendre collocation converges as h^(2·degree) and Radau
as h^(2·degree − 1) for smooth solutions (Hairer & Wanner, Solving ODEs II, IV.5);
tests/control/test_collocation.py measures both orders. :func:`interval_defects`
integrates each interval of an optimum with CVODES from its mesh state (the error
estimate of mesh refinement, ``dde.optimize.solve``).

Nothing here is model-specific: :mod:`dde.optimize.problem` builds the functions
from a spec and the formulated system of the model.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

SCHEMES = ("legendre", "radau")
TRANSCRIPTIONS = ("implicit", "explicit")


@dataclass(frozen=True)
class Signal:
    """One decision signal: ``degree`` of its polynomial per interval (0: constant),
    bounds on its value, ``continuous`` across mesh points (degree ≥ 1), with its first
    ``smooth`` derivatives too (C^smooth, smooth < degree)."""

    name: str
    degree: int = 0
    lower: float = -np.inf
    upper: float = np.inf
    continuous: bool = False
    smooth: int = 0  # continuous derivatives too (continuous signals; < degree)


@dataclass
class Problem:
    """An optimal-control problem in the functions' common signature
    ``(t, x, c, t0, h, p)``: c the stacked coefficients of every signal on one interval.

    ``ode`` gives ẋ; ``dae`` (the implicit transcription) the residual
    F(t, x, ẋ, z, c, t0, h, p) of nx + ``nz`` rows, with ``z_guess(t, x, c, t0, h, p)``
    the algebraic variables of a guess (default 0); ``transcription`` says which of
    them the NLP collocates. ``running`` is the integrand of the cost (scalar); ``path``
    the path constraints (bounds ``path_lower``/``path_upper``) at every collocation
    and mesh point; ``terminal_cost(x, T)`` a scalar; ``terminal(x, T)`` the terminal
    equality constraints (= ``terminal_target``, within ± ``terminal_tol``).

    The horizon is [``t_start``, T] (``x0`` the state at ``t_start``; 0 by default).
    ``start_join`` and ``end_join``, in the common signature, are equalities (= 0) at the
    horizon's start (first interval, state ``x0``) and end (last interval, s = 1, the
    final state): e.g. a decision signal joining the law that acts outside a window.
    """

    ode: ca.Function | None
    nx: int
    signals: list[Signal]
    x0: np.ndarray
    p: np.ndarray
    t_final: float
    free_time: bool = False
    t_bounds: tuple[float, float] = (0.0, np.inf)
    time_weight: float = 0.0
    running: ca.Function | None = None
    path: ca.Function | None = None
    path_lower: np.ndarray | None = None
    path_upper: np.ndarray | None = None
    terminal_cost: ca.Function | None = None
    terminal: ca.Function | None = None
    terminal_target: np.ndarray | None = None
    terminal_tol: float = 0.0
    x_lower: np.ndarray | None = None
    x_upper: np.ndarray | None = None
    t_start: float = 0.0
    start_join: ca.Function | None = None
    end_join: ca.Function | None = None
    threads: int = 1  # threads evaluating the mapped functions; the answer is the same
    dae: ca.Function | None = None
    nz: int = 0
    z_guess: ca.Function | None = None
    transcription: str = "explicit"
    # the blocks' SX functions and derivatives, shared by the problems made from this one
    # by dataclasses.replace (bisection probes, correction and refinement rounds)
    cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def ncoef(self) -> int:
        return sum(s.degree + 1 for s in self.signals)

    @property
    def implicit(self) -> bool:
        if self.transcription not in TRANSCRIPTIONS:
            raise ValueError(f"transcription {self.transcription!r}; valid: {TRANSCRIPTIONS}")
        if self.transcription == "implicit" and self.dae is None:
            raise ValueError("the implicit transcription needs Problem.dae")
        if self.transcription == "explicit" and self.ode is None:
            raise ValueError("the explicit transcription needs Problem.ode")
        return self.transcription == "implicit"

    @property
    def n_algebraic(self) -> int:
        """Algebraic variables per collocation point (0 in the explicit transcription)."""
        return self.nz if self.implicit else 0


@dataclass
class Solution:
    """The optimizer's answer: mesh, states, coefficients and IPOPT's statistics."""

    scheme: str
    degree: int
    breaks: np.ndarray  # (N + 1,) mesh times [s]
    states: np.ndarray  # (N + 1, nx) at the mesh points
    coll_times: np.ndarray  # (N, degree + 1) interval start and collocation times [s]
    coll_states: np.ndarray  # (N, degree + 1, nx)
    coefficients: dict[str, np.ndarray]  # signal -> (N, degree_s + 1)
    t_final: float
    objective: float
    status: str
    success: bool
    iterations: int
    constraint_violation: float
    stats: dict = field(default_factory=dict)
    algebraic: np.ndarray | None = None  # (N, degree, nz): z at the collocation points
    duals: dict | None = None  # IPOPT's multipliers (lam_g, lam_x) and its layout's key
    groups: np.ndarray | None = None  # (N,) the signal polynomial of each interval

    def signal(self, name: str, t: np.ndarray) -> np.ndarray:
        """Value of a decision signal at times ``t`` (the last interval closes at T)."""
        return evaluate_table(self.breaks, self.coefficients[name], t)

    def state(self, t: np.ndarray) -> np.ndarray:
        """States at times ``t`` from the collocation polynomials, (len(t), nx)."""
        t = np.atleast_1d(np.asarray(t, float))
        k = np.clip(np.searchsorted(self.breaks, t, side="right") - 1, 0, len(self.breaks) - 2)
        h = self.breaks[k + 1] - self.breaks[k]
        s = (t - self.breaks[k]) / h
        tau = np.append(0.0, ca.collocation_points(self.degree, self.scheme))
        out = np.zeros((len(t), self.states.shape[1]))
        for j in range(self.degree + 1):
            lj = np.ones_like(s)
            for r in range(self.degree + 1):
                if r != j:
                    lj *= (s - tau[r]) / (tau[j] - tau[r])
            out += lj[:, None] * self.coll_states[k, j, :]
        return out

    def algebraic_at(self, t: np.ndarray) -> np.ndarray | None:
        """The algebraic variables at times ``t``: their value at the nearest collocation
        point of the interval holding t (a guess, not an interpolant), or None."""
        if self.algebraic is None or not self.algebraic.shape[-1]:
            return None
        t = np.atleast_1d(np.asarray(t, float))
        k = np.clip(np.searchsorted(self.breaks, t, side="right") - 1, 0, len(self.breaks) - 2)
        pts = self.coll_times[k, 1:]
        j = np.argmin(np.abs(pts - t[:, None]), axis=1)
        return self.algebraic[k, j, :]


def evaluate_table(breaks: np.ndarray, coef: np.ndarray, t) -> np.ndarray:
    """Σ_j coef[k, j] s^j on interval k ∋ t, s = (t − t_k)/h_k (numeric twin of the
    ``table`` controller's expression)."""
    t = np.atleast_1d(np.asarray(t, float))
    k = np.clip(np.searchsorted(breaks, t, side="right") - 1, 0, len(breaks) - 2)
    s = (t - breaks[k]) / (breaks[k + 1] - breaks[k])
    return sum(coef[k, j] * s**j for j in range(coef.shape[1]))


def coefficients(degree: int, scheme: str) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                   np.ndarray]:
    """τ (0 and the collocation points), C (C[r, j] = ℓ_r'(τ_j)), D (ℓ_r(1)), B (∫ℓ_r)."""
    tau = np.append(0.0, ca.collocation_points(degree, scheme))
    C = np.zeros((degree + 1, degree + 1))
    D = np.zeros(degree + 1)
    B = np.zeros(degree + 1)
    for j in range(degree + 1):
        basis = np.poly1d([1.0])
        for r in range(degree + 1):
            if r != j:
                basis *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        D[j] = basis(1.0)
        dp = np.polyder(basis)
        C[j, :] = dp(tau)
        B[j] = np.polyint(basis)(1.0)
    return tau, C, D, B


def warm_start(sol: Solution, scale: float = 1.0):
    """(state guess, signal guesses) for :func:`solve` from a previous optimum: its
    trajectory at t · ``scale`` (``scale`` = T_old / T_new compresses it onto a shorter
    horizon), held at its ends. (``solve(..., warm=sol)`` also takes its algebraic
    variables and, on the same mesh, its multipliers.)"""
    lo, hi = sol.breaks[0], sol.breaks[-1]

    def gx(t):
        return sol.state(np.clip(np.atleast_1d(t) * scale, lo, hi))

    gw = {n: (lambda t, n=n: sol.signal(n, np.clip(np.atleast_1d(t) * scale, lo, hi)))
          for n in sol.coefficients}
    return gx, gw


def _coef_slices(signals: list[Signal]) -> list[slice]:
    out, i = [], 0
    for s in signals:
        out.append(slice(i, i + s.degree + 1))
        i += s.degree + 1
    return out


def _sample_matrix(pb: Problem, degree: int, scheme: str) -> tuple[np.ndarray, np.ndarray,
                                                                    np.ndarray]:
    """S (samples × coefficients) giving the bounded signals' values at the interval's
    start, collocation points and end, with their lower and upper bounds."""
    tau = np.append(0.0, ca.collocation_points(degree, scheme))
    sample_s = np.unique(np.append(tau, 1.0))
    rows, lo, hi = [], [], []
    for sig, sl in zip(pb.signals, _coef_slices(pb.signals), strict=True):
        if np.isfinite(sig.lower) or np.isfinite(sig.upper):
            for sv in sample_s if sig.degree else [0.0]:
                row = np.zeros(pb.ncoef)
                row[sl] = sv ** np.arange(sig.degree + 1)
                rows.append(row)
                lo.append(sig.lower)
                hi.append(sig.upper)
    return np.array(rows).reshape(-1, pb.ncoef), np.array(lo, float), np.array(hi, float)


IPOPT_FORCED = {"option_file_name": ""}
"""issue 31: set on every solve, after the caller's options: IPOPT reads no options file
(an ``ipopt.opt`` in the working folder would change the solve unseen, and its
``output_file`` line write anywhere); the spec's options are an allow-list
(:mod:`dde.spec.ipopt`)."""


# --------------------------------------------------------------------------- blocks
@dataclass
class _BlockFunctions:
    """One block's SX functions of (v, q): v its variables, q its per-copy parameters:
    g, L, ∂g/∂v (sparse), ∂L/∂v, and ``second(v, q, σ, μ)``, the upper triangle of
    ∇²(σ L + μᵀ g), built on first use (not for L-BFGS). Separate functions, so that
    IPOPT's evaluation of one never computes the others."""

    name: str
    value_g: ca.Function
    value_L: ca.Function
    jac: ca.Function
    grad: ca.Function
    v: ca.SX
    q: ca.SX
    g: ca.SX
    L: ca.SX
    jac_rows: np.ndarray
    jac_cols: np.ndarray
    _second: ca.Function | None = None
    _hess_rows: np.ndarray | None = None
    _hess_cols: np.ndarray | None = None
    row_kind: np.ndarray | None = None  # the interval's rows: dyn, path, cont, sample
    row_point: np.ndarray | None = None  # their collocation point (1 … degree; 0: none)
    col_kind: np.ndarray | None = None  # its variables: Xk, Xc, Z, c, Xn, T

    @property
    def ng(self) -> int:
        return self.g.numel()

    def second(self) -> tuple[ca.Function, np.ndarray, np.ndarray]:
        if self._second is None:
            sigma = ca.SX.sym("sigma")
            mu = ca.SX.sym("mu", self.ng)
            lag = sigma * self.L + (ca.dot(mu, self.g) if self.ng else 0)
            H = ca.triu(ca.hessian(lag, self.v)[0])
            self._second = ca.Function("block_hessian", [self.v, self.q, sigma, mu], [H])
            r, c = H.sparsity().get_triplet()
            self._hess_rows, self._hess_cols = np.array(r, int), np.array(c, int)
        return self._second, self._hess_rows, self._hess_cols


def _block(name: str, v: ca.SX, q: ca.SX, g: ca.SX, L) -> _BlockFunctions:
    g = ca.vertcat(g) if g is not None else ca.SX(0, 1)
    L = ca.SX(L) if not isinstance(L, ca.SX) else L
    J = ca.jacobian(g, v)
    grad = ca.densify(ca.gradient(L, v)) if L.numel() else ca.SX.zeros(v.numel())
    r, c = J.sparsity().get_triplet()
    return _BlockFunctions(name, ca.Function(f"{name}_g", [v, q], [g]),
                           ca.Function(f"{name}_L", [v, q], [L]),
                           ca.Function(f"{name}_jac", [v, q], [J]),
                           ca.Function(f"{name}_grad", [v, q], [grad]),
                           v, q, g, L, np.array(r, int), np.array(c, int))


def _interval_functions(pb: Problem, degree: int, scheme: str) -> _BlockFunctions:
    """One mesh interval: v = (X_k, X_c (degree points), Z (degree points), c_k, X_k+1
    [, T when free]), q = ([T when fixed,] m_k, Δm_k) with t_k = t_s + (T − t_s) m_k and
    h_k = (T − t_s) Δm_k. g: the dynamics at each collocation point (explicit:
    Σ_r C_rj X_r − h f; implicit: h F(t, X_j, Σ_r C_rj X_r / h, Z_j, ...)), the path
    constraints there, the continuity X(1) − X_k+1, the signal bounds; L: the
    quadrature of the running cost."""
    nx, nz, nc = pb.nx, pb.n_algebraic, pb.ncoef
    tau, Cc, Dc, Bc = coefficients(degree, scheme)
    Xk = ca.SX.sym("Xk", nx)
    Xc = ca.SX.sym("Xc", nx * degree)
    Z = ca.SX.sym("Z", nz * degree)
    c = ca.SX.sym("c", nc)
    Xn = ca.SX.sym("Xn", nx)
    T = ca.SX.sym("T")
    m0, dm = ca.SX.sym("m0"), ca.SX.sym("dm")
    ts = float(pb.t_start)
    t0 = ts + (T - ts) * m0
    h = (T - ts) * dm
    p = ca.DM(pb.p)
    pts = [Xk] + [Xc[j * nx:(j + 1) * nx] for j in range(degree)]
    rows, kinds, points, L = [], [], [], ca.SX(0)

    def add(expr, kind, point=0):
        rows.append(expr)
        kinds.extend([kind] * expr.numel())
        points.extend([point] * expr.numel())

    for j in range(1, degree + 1):
        tj = t0 + tau[j] * h
        xp = sum(Cc[r, j] * pts[r] for r in range(degree + 1))
        if pb.implicit:
            zj = Z[(j - 1) * nz:j * nz]
            add(h * pb.dae(tj, pts[j], xp / h, zj, c, t0, h, p), "dyn", j)
        else:
            add(xp - h * pb.ode(tj, pts[j], c, t0, h, p), "dyn", j)
        if pb.path is not None:
            add(pb.path(tj, pts[j], c, t0, h, p), "path", j)
        if pb.running is not None:
            L = L + Bc[j] * h * pb.running(tj, pts[j], c, t0, h, p)
    add(sum(Dc[r] * pts[r] for r in range(degree + 1)) - Xn, "cont")
    if pb.path is not None and not (scheme == "radau" and tau[-1] == 1.0):
        add(pb.path(t0 + h, Xn, c, t0, h, p), "path")  # Radau: the end is a point
    S = _sample_matrix(pb, degree, scheme)[0]
    if S.shape[0]:
        add(ca.mtimes(ca.DM(S), c), "sample")
    v = ca.vertcat(Xk, Xc, Z, c, Xn, T) if pb.free_time else ca.vertcat(Xk, Xc, Z, c, Xn)
    q = ca.vertcat(m0, dm) if pb.free_time else ca.vertcat(T, m0, dm)
    out = _block("interval", v, q, ca.vertcat(*rows), L)
    out.row_kind = np.array(kinds)
    out.row_point = np.array(points, int)
    out.col_kind = np.array(["Xk"] * nx + ["Xc"] * (nx * degree) + ["Z"] * (nz * degree)
                            + ["c"] * nc + ["Xn"] * nx + (["T"] if pb.free_time else []))
    return out


def _interval_bounds(pb: Problem, degree: int, scheme: str) -> tuple[np.ndarray, np.ndarray]:
    nx, nz = pb.nx, pb.n_algebraic
    lo, hi = [], []
    tau = coefficients(degree, scheme)[0]
    npath = 0 if pb.path is None else len(pb.path_lower)
    for _ in range(degree):
        lo += [np.zeros(nx + nz)]
        hi += [np.zeros(nx + nz)]
        if npath:
            lo.append(pb.path_lower)
            hi.append(pb.path_upper)
    lo.append(np.zeros(nx))
    hi.append(np.zeros(nx))
    if npath and not (scheme == "radau" and tau[-1] == 1.0):
        lo.append(pb.path_lower)
        hi.append(pb.path_upper)
    _, s_lo, s_hi = _sample_matrix(pb, degree, scheme)
    lo.append(s_lo)
    hi.append(s_hi)
    return np.concatenate(lo), np.concatenate(hi)


def _functions(pb: Problem, degree: int, scheme: str) -> dict:
    """Every block's functions of ``pb`` (cached on the problem, shared by its copies)."""
    key = (degree, scheme, pb.free_time, pb.transcription, id(pb.ode), id(pb.dae),
           id(pb.running), id(pb.path), id(pb.terminal), id(pb.terminal_cost),
           id(pb.start_join), id(pb.end_join), float(pb.t_start), tuple(np.ravel(pb.p)),
           pb.time_weight, tuple(pb.signals))
    hit = pb.cache.get(key)
    if hit is not None and hit["keep"] == (pb.ode, pb.dae, pb.running, pb.path, pb.terminal,
                                           pb.terminal_cost, pb.start_join, pb.end_join):
        return hit
    nx, nc = pb.nx, pb.ncoef
    out = {"interval": _interval_functions(pb, degree, scheme),
           "keep": (pb.ode, pb.dae, pb.running, pb.path, pb.terminal, pb.terminal_cost,
                    pb.start_join, pb.end_join)}
    slices = _coef_slices(pb.signals)
    cont = [(sig, sl) for sig, sl in zip(pb.signals, slices, strict=True)
            if sig.continuous and sig.degree]
    from math import factorial

    def joined(a, b, r, sig, sl, order):
        """Derivatives 0 … order of a signal: the first interval's at s = 1 minus the
        second's at s = 0, both in units of the second's h (r = h_k+1 / h_k)."""
        ca_, cb_, n = a[sl], b[sl], sig.degree
        return [sum(ca_[m] * factorial(m) / factorial(m - j) for m in range(j, n + 1))
                * r**j - cb_[j] * factorial(j) for j in range(order + 1)]

    a, b, r = ca.SX.sym("ca", nc), ca.SX.sym("cb", nc), ca.SX.sym("r")
    if cont:  # continuity of signals (and of their first derivatives) across mesh points
        g = ca.vertcat(*[row for sig, sl in cont
                         for row in joined(a, b, r, sig, sl, min(sig.smooth, sig.degree))])
        out["continuity"] = _block("continuity", ca.vertcat(a, b), r, g, 0)
    if nc:  # two intervals of one signal polynomial (a refined mesh): every derivative
        g = ca.vertcat(*[row for sig, sl in zip(pb.signals, slices, strict=True)
                         for row in joined(a, b, r, sig, sl, sig.degree)])
        out["tie"] = _block("tie", ca.vertcat(a, b), r, g, 0)
    T = ca.SX.sym("T")
    X = ca.SX.sym("X", nx)
    tvar = [T] if pb.free_time else []
    tpar = ca.SX.sym("q", 0) if pb.free_time else T
    if pb.terminal is not None or pb.terminal_cost is not None:
        g = pb.terminal(X, T) if pb.terminal is not None else ca.SX(0, 1)
        L = pb.terminal_cost(X, T) if pb.terminal_cost is not None else ca.SX(0)
        out["terminal"] = _block("terminal", ca.vertcat(X, *tvar), tpar, g, L)
    ts = float(pb.t_start)
    p = ca.DM(pb.p)
    for name, join in (("start_join", pb.start_join), ("end_join", pb.end_join)):
        if join is None:
            continue
        c = ca.SX.sym("c", nc)
        m0, dm = ca.SX.sym("m0"), ca.SX.sym("dm")
        t0, h = ts + (T - ts) * m0, (T - ts) * dm
        t = t0 if name == "start_join" else t0 + h
        q = ca.vertcat(m0, dm) if pb.free_time else ca.vertcat(T, m0, dm)
        out[name] = _block(name, ca.vertcat(X, c, *tvar), q, join(t, X, c, t0, h, p), 0)
    if pb.free_time and pb.time_weight:
        out["time"] = _block("time", ca.vertcat(T), ca.SX.sym("q", 0), ca.SX(0, 1),
                             pb.time_weight * T)
    if len(pb.cache) >= 4:  # a few variants (fixed and free T, two transcriptions)
        pb.cache.clear()
    pb.cache[key] = out
    return out


@dataclass
class _Layout:
    """Where each variable lives in the NLP's vector: [T], X_0, then per interval
    (c_k, X_c,k, Z_k, X_k+1)."""

    N: int
    nx: int
    nz: int
    nc: int
    degree: int
    free: bool

    @property
    def base(self) -> int:
        return 1 if self.free else 0

    @property
    def stride(self) -> int:
        return self.nc + self.nx * self.degree + self.nz * self.degree + self.nx

    @property
    def size(self) -> int:
        return self.base + self.nx + self.N * self.stride

    def start(self, k: int) -> int:
        return self.base + self.nx + k * self.stride

    def X(self, k: int) -> np.ndarray:
        if k == 0:
            return np.arange(self.base, self.base + self.nx)
        s = self.start(k - 1) + self.stride - self.nx
        return np.arange(s, s + self.nx)

    def C(self, k: int) -> np.ndarray:
        return np.arange(self.start(k), self.start(k) + self.nc)

    def Xc(self, k: int) -> np.ndarray:
        s = self.start(k) + self.nc
        return np.arange(s, s + self.nx * self.degree)

    def Z(self, k: int) -> np.ndarray:
        s = self.start(k) + self.nc + self.nx * self.degree
        return np.arange(s, s + self.nz * self.degree)

    def T(self) -> np.ndarray:
        return np.arange(1 if self.free else 0)


@dataclass
class _Copies:
    """A block's copies in one NLP: variable indices (n_v, n), parameters (n_q, n) and
    constraint bounds (n_g · n,)."""

    f: _BlockFunctions
    idx: np.ndarray
    q: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    threads: int = 1
    where: np.ndarray | None = None  # joins and ties: the mesh point of each copy

    @property
    def n(self) -> int:
        return self.idx.shape[1]


def _copies(pb: Problem, fns: dict, lay: _Layout, mesh: np.ndarray, degree: int,
            scheme: str, groups: np.ndarray | None = None) -> list[_Copies]:
    N = lay.N
    tied = np.zeros(max(N - 1, 0), bool) if groups is None \
        else np.asarray(groups[1:]) == np.asarray(groups[:-1])
    Tq = [] if pb.free_time else [float(pb.t_final)]
    m0, dm = mesh[:-1], np.diff(mesh)
    out = []
    iv = np.stack([np.concatenate([lay.X(k), lay.Xc(k), lay.Z(k), lay.C(k), lay.X(k + 1),
                                   lay.T()]) for k in range(N)], axis=1)
    iq = np.stack([np.array(Tq + [m0[k], dm[k]]) for k in range(N)], axis=1)
    lo, hi = _interval_bounds(pb, degree, scheme)
    out.append(_Copies(fns["interval"], iv, iq, np.tile(lo, N), np.tile(hi, N),
                       max(1, int(pb.threads))))
    joins = [k for k in range(1, N) if not tied[k - 1]]
    if "continuity" in fns and joins:
        f = fns["continuity"]
        idx = np.stack([np.concatenate([lay.C(k - 1), lay.C(k)]) for k in joins], axis=1)
        r = np.array([[dm[k] / dm[k - 1] for k in joins]])
        out.append(_Copies(f, idx, r, np.zeros(f.ng * len(joins)),
                           np.zeros(f.ng * len(joins)), where=np.array(joins)))
    ties = [k for k in range(1, N) if tied[k - 1]]
    if ties:
        f = fns["tie"]
        idx = np.stack([np.concatenate([lay.C(k - 1), lay.C(k)]) for k in ties], axis=1)
        r = np.array([[dm[k] / dm[k - 1] for k in ties]])
        out.append(_Copies(f, idx, r, np.zeros(f.ng * len(ties)), np.zeros(f.ng * len(ties)),
                           where=np.array(ties)))
    if "terminal" in fns:
        f = fns["terminal"]
        idx = np.concatenate([lay.X(N), lay.T()])[:, None]
        if pb.terminal is not None:
            tgt = np.asarray(pb.terminal_target, float)
            lo, hi = tgt - pb.terminal_tol, tgt + pb.terminal_tol
        else:
            lo = hi = np.zeros(0)
        out.append(_Copies(f, idx, np.array(Tq, float).reshape(-1, 1), lo, hi))
    for name, k in (("start_join", 0), ("end_join", N - 1)):
        if name in fns:
            f = fns[name]
            x = lay.X(0) if name == "start_join" else lay.X(N)
            idx = np.concatenate([x, lay.C(k), lay.T()])[:, None]
            q = np.array(Tq + [m0[k], dm[k]], float).reshape(-1, 1)
            out.append(_Copies(f, idx, q, np.zeros(f.ng), np.zeros(f.ng)))
    if "time" in fns:
        out.append(_Copies(fns["time"], np.array([[0]]), np.zeros((0, 1)), np.zeros(0),
                           np.zeros(0)))
    return out


def _scatter(n_rows: int, n_cols: int, rows: np.ndarray, cols: np.ndarray
             ) -> tuple[ca.Sparsity, ca.DM]:
    """The sparsity of a matrix given by triplets (duplicates summed) and the constant
    assembly matrix mapping the triplets' values to its nonzeros (in CCS order)."""
    keys = cols.astype(np.int64) * n_rows + rows.astype(np.int64)
    uniq, inverse = np.unique(keys, return_inverse=True)
    sp = ca.Sparsity.triplet(n_rows, n_cols, (uniq % n_rows).tolist(),
                             (uniq // n_rows).tolist())
    asm = ca.DM(ca.Sparsity.triplet(len(uniq), len(keys), inverse.tolist(),
                                    list(range(len(keys)))), 1.0)
    return sp, asm


def _dm(a: np.ndarray) -> ca.DM:
    """A 2-D array as a DM, zero rows included (numpy's empty arrays lose their shape)."""
    a = np.asarray(a, float)
    return ca.DM(a) if a.size else ca.DM(*a.shape)


def _mapped(f: ca.Function, n: int, threads: int) -> ca.Function:
    if n == 1:
        return f
    return f.map(n, "thread", threads) if threads > 1 else f.map(n)


def _nlp_functions(blocks: list[_Copies], nv: int, hessian: bool):
    """(V, f, g, grad_f, jac_g, hess_lag or None): the NLP in MX and its derivative
    functions for ``nlpsol``, assembled from the blocks' mapped SX functions."""
    V = ca.MX.sym("V", nv)
    P = ca.MX.sym("P", 0)
    lam_f = ca.MX.sym("lam_f")
    ng_total = sum(b.f.ng * b.n for b in blocks)
    lam_g = ca.MX.sym("lam_g", ng_total)
    f, g_parts, grad_vals, grad_rows = 0, [], [], []
    j_vals, j_rows, j_cols = [], [], []
    h_vals, h_rows, h_cols = [], [], []
    row0 = 0
    for b in blocks:
        n, ng = b.n, b.f.ng
        loc = ca.reshape(V[b.idx.T.ravel().tolist()], b.idx.shape[0], n)
        q = _dm(b.q)
        has_L = not b.f.L.is_zero()
        if has_L:
            f = f + ca.sum2(_mapped(b.f.value_L, n, b.threads)(loc, q))
            grad_vals.append(ca.vec(_mapped(b.f.grad, n, b.threads)(loc, q)))
            grad_rows.append(b.idx.T.ravel())
        if ng:
            g_parts.append(ca.vec(_mapped(b.f.value_g, n, b.threads)(loc, q)))
            J = _mapped(b.f.jac, n, b.threads)(loc, q)
            nnz = len(b.f.jac_rows)
            j_vals.append(ca.sparsity_cast(J, ca.Sparsity.dense(nnz * n, 1)))
            k = np.repeat(np.arange(n), nnz)
            j_rows.append(row0 + k * ng + np.tile(b.f.jac_rows, n))
            j_cols.append(b.idx[np.tile(b.f.jac_cols, n), k])
        if hessian:
            fh, hr, hc = b.f.second()
            if len(hr):
                mu = ca.reshape(lam_g[row0:row0 + ng * n], ng, n) if ng else ca.MX(0, n)
                H = _mapped(fh, n, b.threads)(loc, q, ca.repmat(lam_f, 1, n), mu)
                h_vals.append(ca.sparsity_cast(H, ca.Sparsity.dense(len(hr) * n, 1)))
                k = np.repeat(np.arange(n), len(hr))
                a, c = b.idx[np.tile(hr, n), k], b.idx[np.tile(hc, n), k]
                h_rows.append(np.minimum(a, c))
                h_cols.append(np.maximum(a, c))
        row0 += ng * n
    g = ca.vertcat(*g_parts) if g_parts else ca.MX(0, 1)
    if grad_vals:
        rows = np.concatenate(grad_rows)
        sp, asm = _scatter(nv, 1, rows, np.zeros(len(rows), int))
        grad_f = ca.densify(ca.sparsity_cast(ca.mtimes(asm, ca.vertcat(*grad_vals)), sp))
    else:
        grad_f = ca.MX.zeros(nv)
        f = ca.MX(0)
    if j_vals:
        sp, asm = _scatter(ng_total, nv, np.concatenate(j_rows), np.concatenate(j_cols))
        jac = ca.sparsity_cast(ca.mtimes(asm, ca.vertcat(*j_vals)), sp)
    else:
        jac = ca.MX(ng_total, nv)
    fg = ca.Function("grad_f", [V, P], [f, grad_f], ["x", "p"], ["f", "grad_f_x"])
    fj = ca.Function("jac_g", [V, P], [g, jac], ["x", "p"], ["g", "jac_g_x"])
    fh = None
    if hessian:
        if h_vals:
            sp, asm = _scatter(nv, nv, np.concatenate(h_rows), np.concatenate(h_cols))
            H = ca.sparsity_cast(ca.mtimes(asm, ca.vertcat(*h_vals)), sp)
        else:
            H = ca.MX(ca.Sparsity(nv, nv))
        fh = ca.Function("hess_lag", [V, P, lam_f, lam_g], [H],
                         ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])
    return V, f, g, fg, fj, fh


def ipopt_settings(ipopt: dict | None) -> dict:
    """nlpsol's options: dde's IPOPT defaults, then ``ipopt`` (names with or without the
    ``ipopt.`` prefix)."""
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "calc_lam_p": False,
            "ipopt.max_iter": 500, "ipopt.tol": 1e-10}
    opts.update({k if k.startswith("ipopt.") else f"ipopt.{k}": v
                 for k, v in (ipopt or {}).items()})
    # IPOPT never reads an options file dde did not write (an ipopt.opt in the working
    # folder; the spec's options are an allow-list, dde.spec.ipopt)
    opts.update({f"ipopt.{k}": v for k, v in IPOPT_FORCED.items()})
    return opts


def _guess_vector(pb: Problem, lay: _Layout, mesh: np.ndarray, degree: int, scheme: str,
                  gx, gw, gz, T_guess: float) -> np.ndarray:
    N, nx, nz = lay.N, pb.nx, lay.nz
    tau = coefficients(degree, scheme)[0]
    ts = float(pb.t_start)
    tb = ts + (T_guess - ts) * mesh
    w0 = np.zeros(lay.size)
    if pb.free_time:
        w0[0] = T_guess
    gx = gx or (lambda t: np.tile(pb.x0, (len(np.atleast_1d(t)), 1)))
    gw = gw or {}
    xm = np.asarray(gx(tb), float).reshape(N + 1, nx)
    xm[0] = pb.x0
    tc = tb[:-1, None] + tau[None, 1:] * np.diff(tb)[:, None]
    xc = np.asarray(gx(tc.ravel()), float).reshape(N, degree, nx)
    coef = np.zeros((N, pb.ncoef))
    for sig, sl in zip(pb.signals, _coef_slices(pb.signals), strict=True):
        if sig.name not in gw:
            continue
        s = np.linspace(0, 1, 2 * sig.degree + 3)
        vals = np.asarray(gw[sig.name]((tb[:-1, None] + s[None, :] * np.diff(tb)[:, None]
                                        ).ravel()), float).reshape(N, len(s))
        if sig.degree:
            coef[:, sl] = np.polynomial.polynomial.polyfit(s, vals.T, sig.degree).T
        else:
            coef[:, sl] = vals.mean(axis=1, keepdims=True)
    z = np.zeros((N, degree, nz))
    if nz:
        got = gz(tc.ravel()) if gz is not None else None
        if got is not None:
            z = np.asarray(got, float).reshape(N, degree, nz)
        elif pb.z_guess is not None:
            h = np.repeat(np.diff(tb), degree)
            t0 = np.repeat(tb[:-1], degree)
            cc = np.repeat(coef, degree, axis=0)
            zg = pb.z_guess.map(N * degree)(
                tc.reshape(1, -1), _dm(xc.reshape(-1, nx).T), _dm(cc.T), t0.reshape(1, -1),
                h.reshape(1, -1), ca.repmat(ca.DM(pb.p), 1, N * degree))
            z = np.array(zg, float).T.reshape(N, degree, nz)
    w0[lay.X(0)] = xm[0]
    for k in range(N):
        w0[lay.C(k)] = coef[k]
        w0[lay.Xc(k)] = xc[k].ravel()
        w0[lay.Z(k)] = z[k].ravel()
        w0[lay.X(k + 1)] = xm[k + 1]
    return np.nan_to_num(w0)


def solve(problem: Problem, mesh: np.ndarray, degree: int = 3, scheme: str = "radau",
          guess_x=None, guess_w=None, ipopt: dict | None = None,
          warm: Solution | None = None, warm_scale: float = 1.0,
          groups: np.ndarray | None = None) -> Solution:
    """Transcribe and solve ``problem`` on ``mesh`` (normalized breaks 0 … 1).

    ``guess_x(t)`` → (len(t), nx) and ``guess_w[name](t)`` → values give the initial
    guess (default: the initial state held, signals 0); ``warm``, a previous optimum,
    replaces them (its states, signals and algebraic variables at t · ``warm_scale``;
    on the same mesh and horizon also IPOPT's multipliers, with a warm-start point).
    ``ipopt``: IPOPT options. ``groups`` (N,): consecutive intervals with the same
    group carry one polynomial per signal (a refined state mesh, the signals' kept), by
    equalities of every derivative where they meet. The best iterate is returned whatever
    IPOPT's status (``success`` says).
    """
    import time

    if scheme not in SCHEMES:
        raise ValueError(f"scheme {scheme!r}; valid: {SCHEMES}")
    pb = problem
    t_build = time.perf_counter()
    mesh = np.asarray(mesh, float)
    N, nx, nc = len(mesh) - 1, pb.nx, pb.ncoef
    nz = pb.n_algebraic
    ts = float(pb.t_start)
    if not ts < pb.t_final:
        raise ValueError(f"t_start {ts} must be below t_final {pb.t_final}")
    lay = _Layout(N, nx, nz, nc, degree, pb.free_time)
    opts = ipopt_settings(ipopt)
    hessian = opts.get("ipopt.hessian_approximation", "exact") != "limited-memory"
    groups = np.arange(N) if groups is None else np.asarray(groups, int)
    if len(groups) != N:
        raise ValueError(f"groups has {len(groups)} entries for {N} intervals")
    blocks = _copies(pb, _functions(pb, degree, scheme), lay, mesh, degree, scheme, groups)
    V, f, g, fg, fj, fh = _nlp_functions(blocks, lay.size, hessian)
    extra = {"grad_f": fg, "jac_g": fj}
    if fh is not None:
        extra["hess_lag"] = fh
    layout_key = (N, nx, nz, nc, degree, scheme, pb.free_time, tuple(np.round(mesh, 15)),
                  tuple(groups.tolist()), int(g.numel()))
    lam0 = {}
    if warm is not None:
        gx, gw = warm_start(warm, warm_scale)
        gz = lambda t: warm.algebraic_at(np.clip(np.atleast_1d(t) * warm_scale,  # noqa: E731
                                                 warm.breaks[0], warm.breaks[-1]))
        same = (warm.duals is not None and warm.duals.get("layout") == layout_key
                and warm_scale == 1.0)
        if same:
            lam0 = {"lam_g0": warm.duals["lam_g"], "lam_x0": warm.duals["lam_x"]}
        elif warm.duals is not None and warm_scale == 1.0:
            lam0 = _refined_duals(pb, warm, lay, mesh, groups, blocks, degree, scheme) or {}
        if lam0:
            opts.setdefault("ipopt.warm_start_init_point", "yes")
            opts.setdefault("ipopt.mu_init", 1e-6 if same else 1e-5)
            opts.setdefault("ipopt.warm_start_bound_push", 1e-9)
            opts.setdefault("ipopt.warm_start_mult_bound_push", 1e-9)
    else:
        gx, gw, gz = guess_x, guess_w, None
    solver = ca.nlpsol("collocation", "ipopt", {"x": V, "f": f, "g": g}, {**opts, **extra})
    build_s = time.perf_counter() - t_build

    # bounds: X_0 = x0, states within their bounds, T within its own
    xl = np.full(nx, -np.inf) if pb.x_lower is None else np.asarray(pb.x_lower, float)
    xu = np.full(nx, np.inf) if pb.x_upper is None else np.asarray(pb.x_upper, float)
    lbw, ubw = np.full(lay.size, -np.inf), np.full(lay.size, np.inf)
    for k in range(N):
        lbw[lay.Xc(k)], ubw[lay.Xc(k)] = np.tile(xl, degree), np.tile(xu, degree)
        lbw[lay.X(k + 1)], ubw[lay.X(k + 1)] = xl, xu
    lbw[lay.X(0)] = ubw[lay.X(0)] = pb.x0
    if pb.free_time:
        lbw[0], ubw[0] = pb.t_bounds
    T_guess = warm.t_final / warm_scale if warm is not None and pb.free_time else pb.t_final
    w0 = _guess_vector(pb, lay, mesh, degree, scheme, gx, gw, gz, T_guess)
    if pb.free_time:
        w0[0] = min(max(w0[0], pb.t_bounds[0]), pb.t_bounds[1])
    lo_g = np.concatenate([b.lbg for b in blocks]) if blocks else np.zeros(0)
    hi_g = np.concatenate([b.ubg for b in blocks]) if blocks else np.zeros(0)
    t_solve = time.perf_counter()
    sol = solver(x0=w0, lbx=lbw, ubx=ubw, lbg=lo_g, ubg=hi_g, **lam0)
    solve_s = time.perf_counter() - t_solve
    stats = solver.stats()
    x = np.array(sol["x"], float).ravel()
    g_val = np.array(sol["g"], float).ravel()
    viol = float(np.max(np.maximum(lo_g - g_val, g_val - hi_g), initial=0.0))
    viol = max(viol, float(np.max(np.maximum(lbw - x, x - ubw), initial=0.0)))
    Tv = float(x[0]) if pb.free_time else float(pb.t_final)
    breaks = ts + (Tv - ts) * mesh
    tau = coefficients(degree, scheme)[0]
    states = np.stack([x[lay.X(k)] for k in range(N + 1)])
    coll = np.stack([np.vstack([x[lay.X(k)], x[lay.Xc(k)].reshape(degree, nx)])
                     for k in range(N)])
    Cm = np.stack([x[lay.C(k)] for k in range(N)]) if nc else np.zeros((N, 0))
    alg = np.stack([x[lay.Z(k)].reshape(degree, nz) for k in range(N)])
    coef = {s.name: Cm[:, sl] for s, sl in zip(pb.signals, _coef_slices(pb.signals),
                                               strict=True)}
    iters = stats.get("iterations", {})
    return Solution(
        scheme=scheme, degree=degree, breaks=breaks, states=states,
        coll_times=breaks[:-1, None] + tau[None, :] * np.diff(breaks)[:, None],
        coll_states=coll, coefficients=coef, t_final=Tv,
        objective=float(sol["f"]), status=str(stats.get("return_status", "")),
        success=bool(stats.get("success", False)), iterations=int(stats.get("iter_count", 0)),
        constraint_violation=viol,
        stats={"inf_pr": float(iters["inf_pr"][-1]) if iters.get("inf_pr") else viol,
               "inf_du": float(iters["inf_du"][-1]) if iters.get("inf_du") else float("nan"),
               "n_variables": int(lay.size), "n_constraints": int(g.numel()),
               "build_s": build_s, "ipopt_s": solve_s, "transcription": pb.transcription,
               "hessian": "exact" if hessian else "limited-memory",
               # where IPOPT's time went: the NLP's functions (wall s), the rest is its own
               **{f"{k}_s": float(stats.get(f"t_wall_nlp_{k}", 0.0))
                  for k in ("f", "g", "grad_f", "jac_g", "hess_l")}},
        algebraic=alg, groups=groups,
        duals={"layout": layout_key, "lam_g": np.array(sol["lam_g"], float).ravel(),
               "lam_x": np.array(sol["lam_x"], float).ravel()},
    )


# --------------------------------------------------------------------------- error estimate
def interval_defects(problem: Problem, sol: Solution, rtol: float = 1e-9,
                     atol: float = 1e-11) -> np.ndarray:
    """The local error of each mesh interval, (N, nx): the state at the interval's end
    when the ODE (``problem.ode``) is integrated by CVODES from the optimum's mesh state
    at its start with the optimum's signals, minus the optimum's next mesh state. This is
    what the replay (one integration over the whole horizon) accumulates, interval by
    interval, before the dynamics propagate it."""
    pb = problem
    if pb.ode is None:
        raise ValueError("interval_defects integrates Problem.ode")
    N, nx, nc = len(sol.breaks) - 1, pb.nx, pb.ncoef
    s = ca.SX.sym("s")
    x = ca.SX.sym("x", nx)
    c, t0, h = ca.SX.sym("c", nc), ca.SX.sym("t0"), ca.SX.sym("h")
    rhs = h * pb.ode(t0 + s * h, x, c, t0, h, ca.DM(pb.p))
    F = ca.integrator("defect", "cvodes", {"x": x, "p": ca.vertcat(c, t0, h), "t": s,
                                           "ode": rhs}, 0.0, 1.0,
                      {"reltol": rtol, "abstol": atol, "max_num_steps": 100000})
    coef = np.hstack([sol.coefficients[sig.name] for sig in pb.signals]) if nc \
        else np.zeros((N, 0))
    P = np.vstack([coef.T, sol.breaks[:-1], np.diff(sol.breaks)])
    end = np.array(F.map(N)(x0=_dm(sol.states[:-1].T), p=_dm(P))["xf"], float).T
    return end - sol.states[1:]


def _solution_vector(sol: Solution, lay: _Layout, signals: list[Signal]) -> np.ndarray:
    """The NLP's variable vector of an optimum (the layout of a fixed-T problem)."""
    x = np.zeros(lay.size)
    coef = np.hstack([sol.coefficients[s.name] for s in signals]) if lay.nc \
        else np.zeros((lay.N, 0))
    x[lay.X(0)] = sol.states[0]
    for k in range(lay.N):
        x[lay.C(k)] = coef[k]
        x[lay.Xc(k)] = sol.coll_states[k, 1:].ravel()
        if lay.nz:
            x[lay.Z(k)] = sol.algebraic[k].ravel()
        x[lay.X(k + 1)] = sol.states[k + 1]
    return x


def propagated_defects(problem: Problem, sol: Solution, defects: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """How the local defects (:func:`interval_defects`) reach the terminal constraints:
    (predicted miss (m,), contributions (N, m)), to first order.

    The signals are held (the replay's table); the collocation equations of every
    interval, linearized at the optimum, carry a defect δ_k of interval k's end state to
    the final state, and the terminal rows' Jacobian G takes it to the targets: one sparse
    LU of the linearized collocation system and one adjoint solve per target give each
    interval's share w_kᵀ δ_k. Their sum predicts the replay's miss (which the caller
    compares with it)."""
    import scipy.sparse as sps
    from scipy.sparse.linalg import splu

    pb = dataclasses.replace(problem, free_time=False, t_final=float(sol.t_final))
    deg, scheme = sol.degree, sol.scheme
    N, nx, nz, nc = len(sol.breaks) - 1, pb.nx, pb.n_algebraic, pb.ncoef
    lay = _Layout(N, nx, nz, nc, deg, False)
    fns = _functions(pb, deg, scheme)
    f = fns["interval"]
    b = _copies(pb, fns, lay, (sol.breaks - sol.breaks[0]) / (sol.breaks[-1] - sol.breaks[0]),
                deg, scheme, sol.groups)[0]
    x = _solution_vector(sol, lay, pb.signals)
    J = f.jac.map(N)(_dm(x[b.idx]), _dm(b.q))
    vals = np.array(J.nonzeros(), float)
    nnz = len(f.jac_rows)
    k = np.repeat(np.arange(N), nnz)
    lr, lc = np.tile(f.jac_rows, N), np.tile(f.jac_cols, N)
    # the square system: per interval its dynamics and continuity rows, and its unknowns
    # X_c, Z, X_k+1 (X_k is the previous interval's X_k+1; X_0 is given)
    eq_rows = np.flatnonzero(np.isin(f.row_kind, ["dyn", "cont"]))
    row_of = np.full(len(f.row_kind), -1)
    row_of[eq_rows] = np.arange(len(eq_rows))
    unk = np.flatnonzero(np.isin(f.col_kind, ["Xc", "Z", "Xn"]))
    col_of = np.full(len(f.col_kind), -1)
    col_of[unk] = np.arange(len(unk))
    n_eq, n_unk = len(eq_rows), len(unk)
    xk = np.flatnonzero(f.col_kind == "Xk")
    xn = np.flatnonzero(f.col_kind == "Xn")
    gcol = np.where(col_of[lc] >= 0, k * n_unk + col_of[lc], -1)
    # X_k (k ≥ 1) is interval k − 1's X_n
    is_xk = f.col_kind[lc] == "Xk"
    pos = np.searchsorted(xk, lc[is_xk])
    gcol[is_xk] = np.where(k[is_xk] > 0, (k[is_xk] - 1) * n_unk + col_of[xn[pos]], -1)
    grow = np.where(row_of[lr] >= 0, k * n_eq + row_of[lr], -1)
    keep = (grow >= 0) & (gcol >= 0)
    A = sps.csc_matrix((vals[keep], (grow[keep], gcol[keep])), shape=(N * n_eq, N * n_unk))
    lu = splu(A)
    cont = np.flatnonzero(f.row_kind[eq_rows] == "cont")  # within one interval's rows
    rhs = np.zeros(N * n_eq)
    for kk in range(N):
        rhs[kk * n_eq + cont] = -defects[kk]
    XN = (N - 1) * n_unk + col_of[xn]
    if pb.terminal is not None:
        X, T = ca.SX.sym("X", nx), ca.SX.sym("T")
        G = np.array(ca.Function("G", [X, T], [ca.jacobian(pb.terminal(X, T), X)])(
            sol.states[-1], sol.t_final), float)
    else:
        G = np.eye(nx)
    adj = np.zeros((N * n_unk, G.shape[0]))
    adj[XN, :] = G.T
    W = lu.solve(adj, trans="T")
    contrib = np.stack([(W[kk * n_eq + cont, :] * (-defects[kk])[:, None]).sum(axis=0)
                        for kk in range(N)])
    return contrib.sum(axis=0), contrib



def _refined_duals(pb: Problem, warm: Solution, lay: _Layout, mesh: np.ndarray,
                   groups: np.ndarray, blocks: list[_Copies], degree: int, scheme: str
                   ) -> dict | None:
    """IPOPT's multipliers of ``warm`` carried onto a refinement of its mesh (every old
    mesh point is a new one; the same problem otherwise), or None.

    An interval that was not split keeps its rows' multipliers. In a split one, the
    multipliers of the collocation equations are B_j λ(t_j) (the rows are h·F, the
    quadrature of ∫ λᵀ F dt), so λ = μ/B_j is interpolated in time from the old points and
    multiplied by B_j again; the continuity rows' multipliers (λ at the mesh points) are
    interpolated between the old mesh points; the rest (path, signal bounds, the new
    ties) starts at 0. Bound multipliers of split intervals' states: the nearest old
    point's, times h_new/h_old (a bound's multiplier is a quadrature weight too)."""
    key = warm.duals.get("layout")
    if key is None or key[2:6] != (lay.nz, lay.nc, degree, scheme) or key[1] != lay.nx:
        return None
    old_free = bool(key[6])
    if old_free != lay.free:  # another objective (the time term): its multipliers are not
        return None           # this problem's
    N_old = len(warm.breaks) - 1
    m_old = (warm.breaks - warm.breaks[0]) / (warm.breaks[-1] - warm.breaks[0])
    pos = np.searchsorted(mesh, m_old)
    if np.any(pos >= len(mesh)) or np.max(np.abs(mesh[np.minimum(pos, len(mesh) - 1)]
                                                 - m_old)) > 1e-12:
        return None  # not a refinement
    parent = np.searchsorted(pos, np.arange(lay.N), side="right") - 1  # new → old interval
    children = np.bincount(parent, minlength=N_old)
    old_groups = warm.groups if warm.groups is not None else np.arange(N_old)
    old_pb = dataclasses.replace(pb, free_time=old_free)
    old_lay = _Layout(N_old, lay.nx, lay.nz, lay.nc, degree, old_free)
    old_blocks = _copies(old_pb, _functions(old_pb, degree, scheme), old_lay, m_old, degree,
                         scheme, old_groups)
    lam_g_old, lam_x_old = warm.duals["lam_g"], warm.duals["lam_x"]

    def rows_of(bl):
        out, r = {}, 0
        for b in bl:
            out[b.f.name] = (b, r)
            r += b.f.ng * b.n
        return out

    old_rows, new_rows = rows_of(old_blocks), rows_of(blocks)
    if set(old_rows) - {"tie", "continuity"} != set(new_rows) - {"tie", "continuity"}:
        return None
    tau, _, _, B = coefficients(degree, scheme)
    f = blocks[0].f
    ng = f.ng
    kind, point = f.row_kind, f.row_point
    dyn = [np.flatnonzero((kind == "dyn") & (point == j)) for j in range(1, degree + 1)]
    cont = np.flatnonzero(kind == "cont")
    G_old = lam_g_old[:ng * N_old].reshape(N_old, ng)
    t_old = (warm.breaks[:-1, None] + tau[None, 1:] * np.diff(warm.breaks)[:, None]).ravel()
    lam_pts = np.stack([G_old[:, dyn[j]] / B[j + 1] for j in range(degree)], axis=1
                       ).reshape(N_old * degree, -1)  # λ at the old points, time order
    nu = G_old[:, cont]  # at the old mesh points 1 … N
    T = warm.t_final
    br = pb.t_start + (T - pb.t_start) * mesh
    t_new = br[:-1, None] + tau[None, 1:] * np.diff(br)[:, None]
    lam_g = np.zeros(sum(b.f.ng * b.n for b in blocks))
    for i in range(lay.N):
        k = parent[i]
        if children[k] == 1:
            lam_g[i * ng:(i + 1) * ng] = G_old[k]
            continue
        row = np.zeros(ng)
        for j in range(degree):
            row[dyn[j]] = B[j + 1] * np.array([np.interp(t_new[i, j], t_old, lam_pts[:, c])
                                               for c in range(lam_pts.shape[1])])
        row[cont] = [np.interp(br[i + 1], warm.breaks[1:], nu[:, c]) for c in range(nu.shape[1])]
        lam_g[i * ng:(i + 1) * ng] = row
    for name, (b, r0) in new_rows.items():
        if name == "interval" or name not in old_rows:
            continue
        ob, o0 = old_rows[name]
        if name in ("tie", "continuity"):  # by the mesh point they join at
            at = {round(float(m_old[w]), 12): c for c, w in enumerate(ob.where)}
            for c, w in enumerate(b.where):
                oc = at.get(round(float(mesh[w]), 12))
                if oc is not None:
                    lam_g[r0 + c * b.f.ng:r0 + (c + 1) * b.f.ng] = \
                        lam_g_old[o0 + oc * ob.f.ng:o0 + (oc + 1) * ob.f.ng]
        elif b.f.ng * b.n == ob.f.ng * ob.n:
            lam_g[r0:r0 + b.f.ng * b.n] = lam_g_old[o0:o0 + ob.f.ng * ob.n]
    lam_x = np.zeros(lay.size)
    lam_x[lay.X(0)] = lam_x_old[old_lay.X(0)]
    if lay.free and old_free:
        lam_x[0] = lam_x_old[0]
    xc_old = np.stack([lam_x_old[old_lay.Xc(k)].reshape(degree, lay.nx) for k in range(N_old)])
    h_old = np.diff(m_old)
    for i in range(lay.N):
        k = parent[i]
        if children[k] == 1:
            for sl_new, sl_old in ((lay.Xc(i), old_lay.Xc(k)), (lay.X(i + 1), old_lay.X(k + 1))):
                lam_x[sl_new] = lam_x_old[sl_old]
            continue
        scale = (mesh[i + 1] - mesh[i]) / h_old[k]
        for j in range(degree):
            jj = int(np.argmin(np.abs(t_old.reshape(N_old, degree)[k] - t_new[i, j])))
            lam_x[lay.Xc(i)[j * lay.nx:(j + 1) * lay.nx]] = scale * xc_old[k, jj]
        end = lay.X(i + 1)
        lam_x[end] = lam_x_old[old_lay.X(k + 1)] if abs(mesh[i + 1] - m_old[k + 1]) < 1e-12 \
            else scale * xc_old[k, -1]
    return {"lam_g0": lam_g, "lam_x0": lam_x}
