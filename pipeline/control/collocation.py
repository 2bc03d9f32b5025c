"""Direct collocation of an optimal-control problem, solved by IPOPT (through CasADi).

The horizon [0, T] (T fixed or a decision) is cut into a mesh of intervals
[t_k, t_k + h_k]. On each interval the state is the polynomial through its value at
the interval start and at ``degree`` collocation points (Gauss–Legendre or Radau IIA,
``casadi.collocation_points``); the ODE ẋ = f(t, x, c_k, t_k, h_k, p) holds at the
collocation points and the state is continuous at the mesh points. The decisions on
interval k are the monomial coefficients c_k of each decision signal w(t) =
Σ_j c_kj s^j in the local time s = (t − t_k)/h_k ∈ [0, 1] (degree 0: piecewise
constant). Integral costs use the collocation quadrature (exact for polynomials of
degree 2·degree − 1 with Legendre points, 2·degree − 2 with Radau points).

Accuracy: at the mesh points Legendre collocation converges as h^(2·degree) and Radau
as h^(2·degree − 1) for smooth solutions (Hairer & Wanner, Solving ODEs II, IV.5);
tests/control/test_collocation.py measures both orders.

Nothing here is model-specific: :mod:`pipeline.run.optimize` builds the functions
from a spec and the formulated first-order system of the model.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

SCHEMES = ("legendre", "radau")


@dataclass(frozen=True)
class Signal:
    """One decision signal: ``degree`` of its polynomial per interval (0: constant),
    bounds on its value, ``continuous`` across mesh points (degree ≥ 1)."""

    name: str
    degree: int = 0
    lower: float = -np.inf
    upper: float = np.inf
    continuous: bool = False


@dataclass
class Problem:
    """An optimal-control problem in the functions' common signature
    ``(t, x, c, t0, h, p)``: c the stacked coefficients of every signal on one interval.

    ``ode`` gives ẋ; ``running`` the integrand of the cost (scalar); ``path`` the path
    constraints (bounds ``path_lower``/``path_upper``) at every collocation and mesh
    point; ``terminal_cost(x, T)`` a scalar; ``terminal(x, T)`` the terminal equality
    constraints (= ``terminal_target``, within ± ``terminal_tol``).
    """

    ode: ca.Function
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

    @property
    def ncoef(self) -> int:
        return sum(s.degree + 1 for s in self.signals)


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

    def signal(self, name: str, t: np.ndarray) -> np.ndarray:
        """Value of a decision signal at times ``t`` (the last interval closes at T)."""
        return evaluate_table(self.breaks, self.coefficients[name], t)

    def state(self, t: np.ndarray) -> np.ndarray:
        """States at times ``t`` from the collocation polynomials, (len(t), nx)."""
        t = np.atleast_1d(np.asarray(t, float))
        k = np.clip(np.searchsorted(self.breaks, t, side="right") - 1, 0, len(self.breaks) - 2)
        h = self.breaks[k + 1] - self.breaks[k]
        s = (t - self.breaks[k]) / h
        tau = (self.coll_times[0] - self.coll_times[0, 0]) / (self.breaks[1] - self.breaks[0])
        out = np.zeros((len(t), self.states.shape[1]))
        for j in range(self.degree + 1):
            lj = np.ones_like(s)
            for r in range(self.degree + 1):
                if r != j:
                    lj *= (s - tau[r]) / (tau[j] - tau[r])
            out += lj[:, None] * self.coll_states[k, j, :]
        return out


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


def _coef_slices(signals: list[Signal]) -> list[slice]:
    out, i = [], 0
    for s in signals:
        out.append(slice(i, i + s.degree + 1))
        i += s.degree + 1
    return out


def solve(problem: Problem, mesh: np.ndarray, degree: int = 3, scheme: str = "radau",
          guess_x=None, guess_w=None, ipopt: dict | None = None) -> Solution:
    """Transcribe and solve ``problem`` on ``mesh`` (normalized breaks 0 … 1).

    ``guess_x(t)`` → (len(t), nx) and ``guess_w[name](t)`` → values give the initial
    guess (default: the initial state held, signals 0). ``ipopt``: IPOPT options.
    The best iterate is returned whatever IPOPT's status (``success`` says).
    """
    if scheme not in SCHEMES:
        raise ValueError(f"scheme {scheme!r}; valid: {SCHEMES}")
    pb = problem
    mesh = np.asarray(mesh, float)
    N, nx, nc = len(mesh) - 1, pb.nx, pb.ncoef
    tau, C, D, B = coefficients(degree, scheme)
    slices = _coef_slices(pb.signals)
    T = ca.MX.sym("T") if pb.free_time else ca.MX(pb.t_final)
    T_guess = pb.t_final
    w, w0, lbw, ubw = [], [], [], []
    g, lbg, ubg = [], [], []
    J = pb.time_weight * T if pb.free_time else ca.MX(0)
    if pb.free_time:
        w.append(T)
        w0.append([T_guess])
        lbw.append([pb.t_bounds[0]])
        ubw.append([pb.t_bounds[1]])
    xl = np.full(nx, -np.inf) if pb.x_lower is None else pb.x_lower
    xu = np.full(nx, np.inf) if pb.x_upper is None else pb.x_upper
    gx = guess_x or (lambda t: np.tile(pb.x0, (len(np.atleast_1d(t)), 1)))
    gw = guess_w or {}

    def fit(name, deg, t0, t1):
        """Least-squares polynomial of the guess signal on [t0, t1] (monomials in s)."""
        if name not in gw:
            return np.zeros(deg + 1)
        s = np.linspace(0, 1, 2 * deg + 3)
        vals = np.asarray(gw[name](t0 + s * (t1 - t0)), float)
        return np.polynomial.polynomial.polyfit(s, vals, deg) if deg else np.array([vals.mean()])

    sample_s = np.unique(np.append(tau, 1.0))
    Xs, Cs, Xk_list = [], [], []
    X0 = ca.MX.sym("X_0", nx)
    w.append(X0)
    w0.append(pb.x0)
    lbw.append(pb.x0)
    ubw.append(pb.x0)
    Xk = X0
    Xk_list.append(X0)
    prev_coef = None
    for k in range(N):
        t0 = T * mesh[k]
        h = T * (mesh[k + 1] - mesh[k])
        g0, g1 = T_guess * mesh[k], T_guess * mesh[k + 1]
        ck = ca.MX.sym(f"c_{k}", nc)
        w.append(ck)
        cg = np.concatenate([fit(s.name, s.degree, g0, g1) for s in pb.signals]) if nc else []
        w0.append(cg)
        lbw.append(np.full(nc, -np.inf))
        ubw.append(np.full(nc, np.inf))
        Cs.append(ck)
        for sig, sl in zip(pb.signals, slices, strict=True):  # bounds on the signal's values
            if np.isfinite(sig.lower) or np.isfinite(sig.upper):
                for sv in sample_s if sig.degree else [0.0]:
                    g.append(ca.dot(ck[sl], ca.DM(sv ** np.arange(sig.degree + 1))))
                    lbg.append([sig.lower])
                    ubg.append([sig.upper])
            if sig.continuous and sig.degree and prev_coef is not None:
                g.append(ca.sum1(prev_coef[sl]) - ck[sl][0])
                lbg.append([0.0])
                ubg.append([0.0])
        prev_coef = ck
        Xc = []
        tg = g0 + tau[1:] * (g1 - g0)
        xg = np.asarray(gx(tg), float).reshape(degree, nx)
        for j in range(degree):
            Xkj = ca.MX.sym(f"X_{k}_{j + 1}", nx)
            Xc.append(Xkj)
            w.append(Xkj)
            w0.append(xg[j])
            lbw.append(xl)
            ubw.append(xu)
        Xs.append([Xk, *Xc])
        Xk_end = D[0] * Xk
        for j in range(1, degree + 1):
            xp = C[0, j] * Xk + sum(C[r, j] * Xc[r - 1] for r in range(1, degree + 1))
            tj = t0 + tau[j] * h
            fj = pb.ode(tj, Xc[j - 1], ck, t0, h, pb.p)
            g.append(h * fj - xp)
            lbg.append(np.zeros(nx))
            ubg.append(np.zeros(nx))
            if pb.running is not None:
                J = J + B[j] * h * pb.running(tj, Xc[j - 1], ck, t0, h, pb.p)
            if pb.path is not None:
                g.append(pb.path(tj, Xc[j - 1], ck, t0, h, pb.p))
                lbg.append(pb.path_lower)
                ubg.append(pb.path_upper)
            Xk_end = Xk_end + D[j] * Xc[j - 1]
        Xk = ca.MX.sym(f"X_{k + 1}", nx)
        w.append(Xk)
        w0.append(np.asarray(gx(np.array([g1])), float).reshape(nx))
        lbw.append(xl)
        ubw.append(xu)
        Xk_list.append(Xk)
        g.append(Xk_end - Xk)
        lbg.append(np.zeros(nx))
        ubg.append(np.zeros(nx))
        if pb.path is not None:
            g.append(pb.path(t0 + h, Xk, ck, t0, h, pb.p))
            lbg.append(pb.path_lower)
            ubg.append(pb.path_upper)
    if pb.terminal is not None:
        g.append(pb.terminal(Xk, T))
        lbg.append(pb.terminal_target - pb.terminal_tol)
        ubg.append(pb.terminal_target + pb.terminal_tol)
    if pb.terminal_cost is not None:
        J = J + pb.terminal_cost(Xk, T)

    wv = ca.vertcat(*w)
    gv = ca.vertcat(*g)
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.max_iter": 500, "ipopt.tol": 1e-10}
    opts.update({k if k.startswith("ipopt.") else f"ipopt.{k}": v
                 for k, v in (ipopt or {}).items()})
    solver = ca.nlpsol("collocation", "ipopt", {"x": wv, "f": J, "g": gv}, opts)
    sol = solver(x0=np.concatenate([np.atleast_1d(np.asarray(a, float)) for a in w0]),
                 lbx=np.concatenate([np.atleast_1d(np.asarray(a, float)) for a in lbw]),
                 ubx=np.concatenate([np.atleast_1d(np.asarray(a, float)) for a in ubw]),
                 lbg=np.concatenate([np.atleast_1d(np.asarray(a, float)) for a in lbg]),
                 ubg=np.concatenate([np.atleast_1d(np.asarray(a, float)) for a in ubg]))
    stats = solver.stats()
    values = ca.Function("values", [wv], [T, ca.horzcat(*Xk_list).T,
                                          ca.horzcat(*[ca.horzcat(*xs) for xs in Xs]).T,
                                          ca.horzcat(*Cs).T if Cs else ca.DM(0, 0)])
    Tv, Xm, Xcoll, Cm = (np.array(v, float) for v in values(sol["x"]))
    Tv = float(Tv.ravel()[0]) if np.size(Tv) else pb.t_final
    g_val = np.array(sol["g"], float).ravel()
    lo = np.concatenate([np.atleast_1d(np.asarray(a, float)) for a in lbg])
    hi = np.concatenate([np.atleast_1d(np.asarray(a, float)) for a in ubg])
    viol = float(np.max(np.maximum(lo - g_val, g_val - hi), initial=0.0))
    breaks = Tv * mesh
    Cm = Cm.reshape(N, nc) if nc else np.zeros((N, 0))
    coef = {s.name: Cm[:, sl] for s, sl in zip(pb.signals, slices, strict=True)}
    iters = stats.get("iterations", {})
    return Solution(
        scheme=scheme, degree=degree, breaks=breaks, states=Xm.reshape(N + 1, nx),
        coll_times=breaks[:-1, None] + tau[None, :] * np.diff(breaks)[:, None],
        coll_states=Xcoll.reshape(N, degree + 1, nx), coefficients=coef, t_final=Tv,
        objective=float(sol["f"]), status=str(stats.get("return_status", "")),
        success=bool(stats.get("success", False)), iterations=int(stats.get("iter_count", 0)),
        constraint_violation=viol,
        stats={"inf_pr": float(iters["inf_pr"][-1]) if iters.get("inf_pr") else viol,
               "inf_du": float(iters["inf_du"][-1]) if iters.get("inf_du") else float("nan"),
               "t_wall_total": float(stats.get("t_wall_total", float("nan"))),
               "n_variables": int(wv.numel()), "n_constraints": int(gv.numel())},
    )
