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

Nothing here is model-specific: :mod:`dde.optimize.problem` builds the functions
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

    The horizon is [``t_start``, T] (``x0`` the state at ``t_start``; 0 by default).
    ``start_join`` and ``end_join``, in the common signature, are equalities (= 0) at the
    horizon's start (first interval, state ``x0``) and end (last interval, s = 1, the
    final state): e.g. a decision signal joining the law that acts outside a window.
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
    t_start: float = 0.0
    start_join: ca.Function | None = None
    end_join: ca.Function | None = None
    threads: int = 1  # threads evaluating the mapped functions; the answer is the same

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


def warm_start(sol: Solution, scale: float = 1.0):
    """(state guess, signal guesses) for :func:`solve` from a previous optimum: its
    trajectory at t · ``scale`` (``scale`` = T_old / T_new compresses it onto a shorter
    horizon), held at its ends."""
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


def solve(problem: Problem, mesh: np.ndarray, degree: int = 3, scheme: str = "radau",
          guess_x=None, guess_w=None, ipopt: dict | None = None) -> Solution:
    """Transcribe and solve ``problem`` on ``mesh`` (normalized breaks 0 … 1).

    ``guess_x(t)`` → (len(t), nx) and ``guess_w[name](t)`` → values give the initial
    guess (default: the initial state held, signals 0). ``ipopt``: IPOPT options.
    The best iterate is returned whatever IPOPT's status (``success`` says).
    The interval function is built once in SX and mapped over the mesh, so IPOPT's
    derivatives (exact Hessian) are those of one interval, evaluated N times (on
    ``problem.threads`` threads).
    """
    if scheme not in SCHEMES:
        raise ValueError(f"scheme {scheme!r}; valid: {SCHEMES}")
    pb = problem
    mesh = np.asarray(mesh, float)
    N, nx, nc = len(mesh) - 1, pb.nx, pb.ncoef
    tau = coefficients(degree, scheme)[0]
    slices = _coef_slices(pb.signals)
    T_guess = pb.t_final
    ts = float(pb.t_start)
    if not ts < T_guess:
        raise ValueError(f"t_start {ts} must be below t_final {T_guess}")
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

    # decision variables, interval by interval: [T], X_0, then (c_k, X_c,k, X_k+1)
    w, w0, lbw, ubw = [], [], [], []
    T = ca.MX.sym("T") if pb.free_time else ca.MX(pb.t_final)
    if pb.free_time:
        w.append(T)
        w0.append([T_guess])
        lbw.append([pb.t_bounds[0]])
        ubw.append([pb.t_bounds[1]])
    X0 = ca.MX.sym("X_0", nx)
    w.append(X0)
    w0.append(pb.x0)
    lbw.append(pb.x0)
    ubw.append(pb.x0)
    Xk_list, Xc_list, C_list = [X0], [], []
    for k in range(N):
        g0 = ts + (T_guess - ts) * mesh[k]
        g1 = ts + (T_guess - ts) * mesh[k + 1]
        ck = ca.MX.sym(f"c_{k}", nc)
        Xc = ca.MX.sym(f"Xc_{k}", nx * degree)
        Xn = ca.MX.sym(f"X_{k + 1}", nx)
        w += [ck, Xc, Xn]
        w0.append(np.concatenate([fit(s.name, s.degree, g0, g1) for s in pb.signals])
                  if nc else np.zeros(0))
        w0.append(np.asarray(gx(g0 + tau[1:] * (g1 - g0)), float).reshape(degree * nx))
        w0.append(np.asarray(gx(np.array([g1])), float).reshape(nx))
        lbw += [np.full(nc, -np.inf), np.tile(xl, degree), xl]
        ubw += [np.full(nc, np.inf), np.tile(xu, degree), xu]
        C_list.append(ck)
        Xc_list.append(Xc)
        Xk_list.append(Xn)
    # the ODE, cost and path functions are mapped over the mesh (one call node each per
    # collocation point index j): their derivatives are those of one point, in SX
    _, Cc, Dc, Bc = coefficients(degree, scheme)
    Xk_m = ca.horzcat(*Xk_list[:-1])
    Xn_m = ca.horzcat(*Xk_list[1:])
    Xc_m = ca.horzcat(*Xc_list)
    C_m = ca.horzcat(*C_list) if nc else ca.MX(0, N)
    t0s = ts + (T - ts) * ca.DM(mesh[:-1]).T
    hs = (T - ts) * ca.DM(np.diff(mesh)).T
    P = ca.repmat(ca.DM(pb.p), 1, N)
    pts = [Xk_m] + [Xc_m[j * nx:(j + 1) * nx, :] for j in range(degree)]
    # with threads > 1 CasADi's thread map evaluates the columns (and their derivatives)
    # side by side: each column is the same computation, so the NLP is the same bit for
    # bit (tests/control/test_collocation.py); 1.35 x on the Table 5.2 problem
    par = ("thread", int(pb.threads)) if pb.threads > 1 else ()
    ode = pb.ode.map(N, *par)
    run = pb.running.map(N, *par) if pb.running is not None else None
    path_f = pb.path.map(N, *par) if pb.path is not None else None
    g, lbg, ubg = [], [], []
    costs = ca.MX.zeros(1, N)
    path = []
    x_end = Dc[0] * Xk_m
    for j in range(1, degree + 1):
        tj = t0s + tau[j] * hs
        fj = ode(tj, pts[j], C_m, t0s, hs, P)
        xp = sum(Cc[r, j] * pts[r] for r in range(degree + 1))
        g.append(ca.vec(fj * ca.repmat(hs, nx, 1) - xp))
        if run is not None:
            costs = costs + Bc[j] * hs * run(tj, pts[j], C_m, t0s, hs, P)
        if path_f is not None:
            path.append(path_f(tj, pts[j], C_m, t0s, hs, P))
        x_end = x_end + Dc[j] * pts[j]
    lbg.append(np.zeros(N * nx * degree))
    ubg.append(np.zeros(N * nx * degree))
    g.append(ca.vec(x_end - Xn_m))
    lbg.append(np.zeros(N * nx))
    ubg.append(np.zeros(N * nx))
    if path_f is not None:
        path.append(path_f(t0s + hs, Xn_m, C_m, t0s, hs, P))
        for block in path:
            g.append(ca.vec(block))
            lbg.append(np.tile(pb.path_lower, N))
            ubg.append(np.tile(pb.path_upper, N))
    S, s_lo, s_hi = _sample_matrix(pb, degree, scheme)
    if S.shape[0]:
        g.append(ca.vec(ca.mtimes(ca.DM(S), C_m)))
        lbg.append(np.tile(s_lo, N))
        ubg.append(np.tile(s_hi, N))
    for sig, sl in zip(pb.signals, slices, strict=True):  # continuity of signals (linear)
        if sig.continuous and sig.degree:
            for k in range(1, N):
                g.append(ca.sum1(C_list[k - 1][sl]) - C_list[k][sl][0])
                lbg.append([0.0])
                ubg.append([0.0])
    J = ca.sum2(costs)
    if pb.free_time:
        J = J + pb.time_weight * T
    Xk = Xk_list[-1]
    if pb.terminal is not None:
        g.append(pb.terminal(Xk, T))
        lbg.append(pb.terminal_target - pb.terminal_tol)
        ubg.append(pb.terminal_target + pb.terminal_tol)
    if pb.terminal_cost is not None:
        J = J + pb.terminal_cost(Xk, T)
    p_dm = ca.DM(pb.p)
    for join, args in ((pb.start_join, (ts, X0, C_list[0], t0s[0], hs[0], p_dm)),
                       (pb.end_join, (T, Xk, C_list[-1], t0s[N - 1], hs[N - 1], p_dm))):
        if join is not None:
            jv = join(*args)
            g.append(jv)
            lbg.append(np.zeros(jv.numel()))
            ubg.append(np.zeros(jv.numel()))

    wv = ca.vertcat(*w)
    gv = ca.vertcat(*g)
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.max_iter": 500, "ipopt.tol": 1e-10}
    opts.update({k if k.startswith("ipopt.") else f"ipopt.{k}": v
                 for k, v in (ipopt or {}).items()})
    # issue 31: IPOPT never reads an options file dde did not write (an ipopt.opt in the
    # working folder; the spec's options are an allow-list, dde.spec.ipopt)
    opts.update({f"ipopt.{k}": v for k, v in IPOPT_FORCED.items()})
    solver = ca.nlpsol("collocation", "ipopt", {"x": wv, "f": J, "g": gv}, opts)

    def flat(parts):
        return np.concatenate([np.atleast_1d(np.asarray(a, float)).ravel() for a in parts])

    lo_g, hi_g = flat(lbg), flat(ubg)
    sol = solver(x0=flat(w0), lbx=flat(lbw), ubx=flat(ubw), lbg=lo_g, ubg=hi_g)
    stats = solver.stats()
    Xcoll = [ca.horzcat(Xk_list[k], ca.reshape(Xc_list[k], nx, degree)) for k in range(N)]
    values = ca.Function("values", [wv], [T, ca.horzcat(*Xk_list).T, ca.horzcat(*Xcoll).T,
                                          ca.horzcat(*C_list).T])
    Tv, Xm, Xcm, Cm = (np.array(v, float) for v in values(sol["x"]))
    Tv = float(Tv.ravel()[0]) if np.size(Tv) else pb.t_final
    g_val = np.array(sol["g"], float).ravel()
    viol = float(np.max(np.maximum(lo_g - g_val, g_val - hi_g), initial=0.0))
    x_bounds = np.maximum(flat(lbw) - np.array(sol["x"]).ravel(),
                          np.array(sol["x"]).ravel() - flat(ubw))
    viol = max(viol, float(np.max(x_bounds, initial=0.0)))
    breaks = ts + (Tv - ts) * mesh
    Cm = Cm.reshape(N, nc) if nc else np.zeros((N, 0))
    coef = {s.name: Cm[:, sl] for s, sl in zip(pb.signals, slices, strict=True)}
    iters = stats.get("iterations", {})
    return Solution(
        scheme=scheme, degree=degree, breaks=breaks, states=Xm.reshape(N + 1, nx),
        coll_times=breaks[:-1, None] + tau[None, :] * np.diff(breaks)[:, None],
        coll_states=Xcm.reshape(N, degree + 1, nx), coefficients=coef, t_final=Tv,
        objective=float(sol["f"]), status=str(stats.get("return_status", "")),
        success=bool(stats.get("success", False)), iterations=int(stats.get("iter_count", 0)),
        constraint_violation=viol,
        stats={"inf_pr": float(iters["inf_pr"][-1]) if iters.get("inf_pr") else viol,
               "inf_du": float(iters["inf_du"][-1]) if iters.get("inf_du") else float("nan"),
               "n_variables": int(wv.numel()), "n_constraints": int(gv.numel())},
    )
