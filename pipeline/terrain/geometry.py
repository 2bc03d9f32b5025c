"""Differential geometry of a terrain and the contact angles of a wheel on it.

All functions accept CasADi SX/MX (symbolic path: exact derivatives by CasADi's
automatic differentiation of :meth:`Terrain.height`) or numpy arrays/floats (numeric
path: the terrains' closed-form derivatives, broadcast over the inputs). DM inputs are
treated as numbers. ``p`` maps parameter names to symbols or numbers; missing names
take the terrain's own values.

Frames (thesis 5.2, with the errata of docs/errata.md): heading θ about z, inclination β,
applied as R_z(θ) R_x(−β). Horizontal forward direction e_f = (cos θ, sin θ, 0), horizontal
left e_n = (−sin θ, cos θ, 0); the wheel's axle (body y) is a = cos β e_n − sin β ẑ and its
in-plane "up" (body z) is w = sin β e_n + cos β ẑ; the wheel plane is span(e_f, w).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np

from dde.terrain._math import as_numeric, is_symbolic, namespace, symbol_class
from dde.terrain.base import Terrain

__all__ = [
    "contact_angle",
    "contact_angle_2d",
    "contact_frame",
    "gradient",
    "hessian",
    "mesh",
    "parameter_values",
    "symbolic_parameters",
    "wheel_plane_angles",
]


# --------------------------------------------------------------------------- helpers
def _to_sym(v: Any, Sym: Any) -> Any:
    if isinstance(v, Sym):
        return v
    if isinstance(v, (ca.SX, ca.MX, ca.DM)):
        return Sym(v)
    return Sym(float(np.asarray(v, dtype=float)))


def _symbolic_derivs(terrain: Terrain, x, y, p, extra: Sequence[Any] = (), order: int = 1):
    """Gradient (2x1) [and Hessian (2x2)] of the height at symbolic (x, y)."""
    Sym = symbol_class(x, y, p, *extra, prefer_mx=terrain.requires_mx)
    v = Sym.sym("terrain_xy", 2)
    h = terrain.height(v[0], v[1], p)
    if order == 1:
        outs = [ca.gradient(h, v)]
    else:
        H, g = ca.hessian(h, v)
        outs = [g, H]
    xy = ca.vertcat(_to_sym(x, Sym), _to_sym(y, Sym))
    if xy.shape != (2, 1):
        raise TypeError("symbolic x and y must be scalars; use Function.map for many points")
    return ca.substitute(outs, [v], [xy])


def _numeric_p(terrain: Terrain, p: Mapping[str, Any] | None) -> dict[str, Any]:
    q = terrain.resolve_parameters(p)
    return {k: as_numeric(v) for k, v in q.items()}


def _grad_pair(terrain: Terrain, x, y, p, extra: Sequence[Any] = ()):
    """(f_x, f_y) as CasADi scalars (symbolic path) or numpy arrays (numeric path)."""
    if is_symbolic(x, y, p, *extra):
        (g,) = _symbolic_derivs(terrain, x, y, p, extra, order=1)
        return g[0], g[1]
    x, y = as_numeric(x), as_numeric(y)
    gx, gy = terrain._grad_np(x, y, _numeric_p(terrain, p))
    return np.asarray(gx, dtype=float), np.asarray(gy, dtype=float)


def _num_args(*args: Any) -> list[Any]:
    return [as_numeric(a) for a in args]


# --------------------------------------------------------------------------- derivatives
def gradient(terrain: Terrain, x: Any, y: Any, p: Mapping[str, Any] | None = None) -> Any:
    """∇f = (f_x, f_y).

    Symbolic inputs: a 2x1 CasADi expression (``casadi.gradient`` of the height).
    Numeric inputs: an array of shape ``(2,) + broadcast(x, y).shape``, component first,
    so ``g[0]`` is f_x on both paths.
    """
    if is_symbolic(x, y, p):
        (g,) = _symbolic_derivs(terrain, x, y, p, order=1)
        return g
    x, y = _num_args(x, y)
    gx, gy = terrain._grad_np(x, y, _numeric_p(terrain, p))
    return np.stack(np.broadcast_arrays(gx, gy), axis=0)


def hessian(terrain: Terrain, x: Any, y: Any, p: Mapping[str, Any] | None = None) -> Any:
    """Hessian [[f_xx, f_xy], [f_xy, f_yy]].

    Symbolic inputs: a 2x2 CasADi expression (``casadi.hessian`` of the height).
    Numeric inputs: an array of shape ``(2, 2) + broadcast(x, y).shape`` (``H[0, 1]`` is
    f_xy on both paths).
    """
    if is_symbolic(x, y, p):
        _, H = _symbolic_derivs(terrain, x, y, p, order=2)
        return H
    x, y = _num_args(x, y)
    hxx, hxy, hyy = np.broadcast_arrays(*terrain._hess_np(x, y, _numeric_p(terrain, p)))
    return np.array([[hxx, hxy], [hxy, hyy]])


# --------------------------------------------------------------------------- contact angles
def contact_angle(
    terrain: Terrain, x: Any, y: Any, theta: Any, p: Mapping[str, Any] | None = None
) -> Any:
    """Wheel–terrain contact angle ε = arctan(∇f(x, y) · (cos θ, sin θ)) (thesis 4.20).

    With y = 0 and θ = 0 this is the two-dimensional ε = arctan f'(x) of thesis 4.1
    (see :func:`contact_angle_2d`).
    """
    gx, gy = _grad_pair(terrain, x, y, p, (theta,))
    if not is_symbolic(gx, gy, theta):
        theta = as_numeric(theta)
    m = namespace(gx, gy, theta)
    return m.atan(gx * m.cos(theta) + gy * m.sin(theta))


def contact_angle_2d(terrain: Terrain, x: Any, p: Mapping[str, Any] | None = None) -> Any:
    """ε(x) = arctan f'(x) (thesis 4.1) for the planar models: the terrain along y = 0."""
    return contact_angle(terrain, x, 0.0, 0.0, p)


def _slopes(terrain, x, y, theta, beta, p):
    gx, gy = _grad_pair(terrain, x, y, p, (theta, beta))
    if not is_symbolic(gx, gy, theta, beta):
        theta, beta = as_numeric(theta), as_numeric(beta)
    m = namespace(gx, gy, theta, beta)
    c, s = m.cos(theta), m.sin(theta)
    gf = gx * c + gy * s  # slope along e_f
    gn = -gx * s + gy * c  # slope along e_n
    return m, gf, gn, m.cos(beta), m.sin(beta), c, s


def wheel_plane_angles(
    terrain: Terrain,
    x: Any,
    y: Any,
    theta: Any,
    beta: Any,
    p: Mapping[str, Any] | None = None,
) -> tuple[Any, Any]:
    """Contact angle δ and lateral angle η of a wheel with heading θ and inclination β.

    Notation: g_f = ∇f·e_f and g_n = ∇f·e_n are the terrain slopes along the horizontal
    forward and left directions; a = cos β e_n − sin β ẑ is the axle (body y) and
    w = sin β e_n + cos β ẑ the wheel plane's up direction (body z), both from
    R_z(θ) R_x(−β) as in thesis 5.22.

    δ (thesis 5.2.1, Fig. 5.9; the g(x, y, θ, β) that 5.33 never prints): the terrain
    meets the wheel plane span(e_f, w) in a curve through the contact point. A point
    s e_f + t w of the plane lies on the terrain when (first order) t cos β = g_f s +
    g_n t sin β, so the curve's slope in the wheel's (e_f, w) coordinates is
    dt/ds = g_f / (cos β − sin β g_n), and::

        δ = atan2(g_f, cos β − sin β g_n)

    which is ε of thesis 4.20 at β = 0. The rolling direction is
    u = cos δ e_f + sin δ w (a terrain tangent; R_z(θ)R_x(−β)R_y(−δ) x̂ of thesis 5.30).

    η (the lateral angle of 5.2.2 and 5.31): the plane P2 normal to the rolling
    direction u (thesis 5.2.1) contains the axle a and v = −sin δ e_f + cos δ w (the
    wheel-centre direction of 5.22). It cuts the terrain in the terrain tangent
    perpendicular to the rolling direction, ℓ = cos η a + sin η v, so η is the angle
    from the axle to that lateral terrain tangent, positive towards v. From ℓ·n = 0 with
    the normal n ∝ (−∇f, 1): tan η = −(a·n)/(v·n); a·n ∝ −(g_n cos β + sin β) and
    v·n ∝ sin δ g_f + cos δ (cos β − sin β g_n) = sqrt(g_f² + (cos β − sin β g_n)²), so::

        η = atan2(g_n cos β + sin β, sqrt(g_f² + (cos β − sin β g_n)²))
          = arcsin(−a·n̂),   n̂ the unit terrain normal,

    i.e. η is the signed angle between the axle and the terrain tangent plane (the two
    arguments' squares sum to 1 + |∇f|²). At β = 0 the axle is the horizontal e_n and η is
    the angle between the terrain tangent plane and the horizontal along the axle
    direction; it equals arctan(g_n) when the wheel heads along a contour (g_f = 0), and
    in general tan η = g_n cos δ. The contact frame R_z(θ) R_x(−β) R_y(−δ) R_x(η) has
    columns (rolling direction, lateral terrain tangent, terrain normal): see
    :func:`contact_frame`.
    """
    m, gf, gn, cb, sb, _, _ = _slopes(terrain, x, y, theta, beta, p)
    den = cb - sb * gn
    delta = m.atan2(gf, den)
    eta = m.atan2(gn * cb + sb, m.sqrt(gf * gf + den * den))
    return delta, eta


def contact_frame(
    terrain: Terrain,
    x: Any,
    y: Any,
    theta: Any,
    beta: Any,
    p: Mapping[str, Any] | None = None,
) -> tuple[Any, Any, Any]:
    """Rolling direction u, lateral terrain tangent ℓ and unit terrain normal n.

    These are the columns of R_z(θ) R_x(−β) R_y(−δ) R_x(η) with (δ, η) from
    :func:`wheel_plane_angles`: u is the no-slip direction of thesis 5.30 and ℓ the
    lateral (no-skid) direction that docs/errata.md prescribes for 5.31 (the terrain tangent
    perpendicular to the rolling direction). Symbolic: three 3x1 CasADi vectors;
    numeric: three arrays of shape ``(3,) + broadcast shape`` (component first, as
    :func:`gradient`).
    """
    m, gf, gn, cb, sb, c, s = _slopes(terrain, x, y, theta, beta, p)
    den = cb - sb * gn
    rho = m.sqrt(gf * gf + den * den)
    cd, sd = den / rho, gf / rho  # cos δ, sin δ
    norm = m.sqrt(rho * rho + (gn * cb + sb) ** 2)
    ce, se = rho / norm, (gn * cb + sb) / norm  # cos η, sin η
    zero = 0.0 * c
    e_f = (c, s, zero)
    e_n = (-s, c, zero)
    zhat = (zero, zero, 1.0 + zero)
    a = tuple(cb * en - sb * zz for en, zz in zip(e_n, zhat, strict=True))
    w = tuple(sb * en + cb * zz for en, zz in zip(e_n, zhat, strict=True))
    u = tuple(cd * ef + sd * ww for ef, ww in zip(e_f, w, strict=True))
    v = tuple(-sd * ef + cd * ww for ef, ww in zip(e_f, w, strict=True))
    lat = tuple(ce * aa + se * vv for aa, vv in zip(a, v, strict=True))
    nrm = tuple(-se * aa + ce * vv for aa, vv in zip(a, v, strict=True))
    if m.name == "casadi":
        return ca.vertcat(*u), ca.vertcat(*lat), ca.vertcat(*nrm)
    return tuple(np.stack(np.broadcast_arrays(*vec), axis=0) for vec in (u, lat, nrm))


# --------------------------------------------------------------------------- parameters
def symbolic_parameters(
    terrain: Terrain, sym: Any = ca.SX, prefix: str = "terrain_"
) -> tuple[dict[str, Any], Any, list[str]]:
    """Fresh symbols for every terrain parameter.

    Returns ``(p, vector, names)``: ``p`` maps each name of ``terrain.parameters()`` to a
    scalar symbol named ``prefix + name``, ``vector`` stacks them (an input of the compiled
    model) and ``names`` gives their order; :func:`parameter_values` gives the values.
    """
    names = list(terrain.parameters())
    if sym is ca.SX:
        # one named SX symbol per parameter: readable expressions, and the stack is symbolic
        syms = [ca.SX.sym(prefix + n) for n in names]
        vec = ca.vertcat(*syms) if syms else ca.SX(0, 1)
        return dict(zip(names, syms, strict=True)), vec, names
    if sym is not ca.MX:
        raise TypeError(f"sym must be casadi.SX or casadi.MX, got {sym!r}")
    vec = ca.MX.sym(f"{prefix}p", len(names))  # MX inputs must be one symbol: slice it
    return {n: vec[i] for i, n in enumerate(names)}, vec, names


def parameter_values(terrain: Terrain) -> np.ndarray:
    """The values of ``terrain.parameters()`` in the order of :func:`symbolic_parameters`."""
    return np.array(list(terrain.parameters().values()), dtype=float)


# --------------------------------------------------------------------------- rendering
def mesh(
    terrain: Terrain,
    x_range: Sequence[float],
    y_range: Sequence[float],
    n: int | Sequence[int] = (50, 50),
    p: Mapping[str, Any] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """A triangle mesh of the terrain over ``x_range`` × ``y_range``.

    ``n`` = (nx, ny) grid points (an int means both, each >= 2). Returns ``vertices``
    (nx·ny, 3) float, vertex ``i·ny + j`` at (x_i, y_j, f(x_i, y_j)), and ``triangles``
    (2 (nx−1)(ny−1), 3) int, counter-clockwise seen from above (normals point up).
    """
    nx, ny = (n, n) if isinstance(n, (int, np.integer)) else tuple(n)
    if nx < 2 or ny < 2:
        raise ValueError(f"mesh needs at least 2 points per axis, got n={n!r}")
    xs = np.linspace(float(x_range[0]), float(x_range[1]), int(nx))
    ys = np.linspace(float(y_range[0]), float(y_range[1]), int(ny))
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    q = _numeric_p(terrain, p)
    Z = np.broadcast_to(np.asarray(terrain.height(X, Y, q), dtype=float), X.shape)
    vertices = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    idx = np.arange(nx * ny).reshape(nx, ny)
    v00 = idx[:-1, :-1].ravel()
    v10 = idx[1:, :-1].ravel()
    v01 = idx[:-1, 1:].ravel()
    v11 = idx[1:, 1:].ravel()
    triangles = np.concatenate(
        [np.column_stack([v00, v10, v11]), np.column_stack([v00, v11, v01])]
    ).astype(np.int64)
    return vertices, triangles
