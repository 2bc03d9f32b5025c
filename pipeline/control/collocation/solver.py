"""Transcribe a collocation problem on a mesh and solve it with IPOPT: dde's IPOPT
settings (``IPOPT_FORCED`` last), the initial point (a guess, or a previous optimum
with its multipliers, carried onto a refined mesh), :func:`solve`."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from dde.control.collocation.blocks import (
    _Copies,
    _copies,
    _dm,
    _functions,
    _Layout,
    _nlp_functions,
)
from dde.control.collocation.problem import (
    SCHEMES,
    Problem,
    Solution,
    _coef_slices,
    coefficients,
    warm_start,
)

IPOPT_FORCED = {"option_file_name": ""}
"""issue 31: set on every solve, after the caller's options: IPOPT reads no options file
(an ``ipopt.opt`` in the working folder would change the solve unseen, and its
``output_file`` line write anywhere); the spec's options are an allow-list
(:mod:`dde.spec.ipopt`)."""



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
