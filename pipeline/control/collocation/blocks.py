"""The NLP of a collocation problem from a few *blocks* (one mesh interval, the join of
two intervals' signals, the terminal state, window joins): each an SX function of its
own variables with its sparse Jacobian and Lagrangian Hessian derived once, mapped over
its copies and scattered into the NLP's sparse matrices by constant assembly matrices
(``grad_f``, ``jac_g``, ``hess_lag`` for ``nlpsol``)."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from dde.control.collocation.problem import Problem, _coef_slices, _sample_matrix, coefficients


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


