"""Closed-loop sanity (issue 30): what a tracking run is warned about, at design time and
after it ran (docs/output-format.md, "Warnings").

A warning is ``{"code", "message"}``: the message names the cause and the fix. They are
written into run.json (``warnings``) and summary.md, counted in summary.csv
(``warnings``), printed on stderr, and turned into exit 3 by ``dde run --strict``.

Before integrating an ``lqr`` run (:func:`design_warnings`):

- ``start_offset``: the initial state against the reference start (the nominal x̄(0)):
  position farther than :data:`OFFSET_FRACTION` of the path's scale, heading more than
  :data:`HEADING_LIMIT`, or a velocity worse than starting at rest (|v₀ − v̄₀| > |v̄₀|);
  the design's cyclic states in a conserved uncontrollable mode are named with it (an
  offset along that mode is never removed);
- ``unstable_start``: the closed loop linearized at the start, A(0) − B(0) K(0), has an
  eigenvalue with positive real part;
- ``uncontrollable_unstable``: a mode of the designed states that no gain can move grows.

After it (:func:`run_warnings`), ``diverged``: the largest cross-track error is more than
the path's scale, or the endpoint error more than :data:`ENDPOINT_FRACTION` of it.

The path's scale (:func:`path_scale`) is its turning radius (circle, Dubins), or the
distance the reference covers in :data:`LINE_SECONDS` (line).
"""

from __future__ import annotations

import math

import numpy as np

OFFSET_FRACTION = 0.25  # of the path's scale: a start offset
ENDPOINT_FRACTION = 0.5  # of the path's scale: an endpoint error after the run
HEADING_LIMIT = math.radians(45.0)
LINE_SECONDS = 5.0  # a line's scale: the distance its reference covers in this time
VELOCITY_SLACK = 0.1  # m/s beyond "worse than at rest"
PLANAR_POSE = ("x", "y", "theta")
EIG_TOL = 1e-6  # relative: a real part above this (times max(1, |λ|max)) grows


def _warning(code: str, message: str) -> dict:
    return {"code": code, "message": message}


def path_scale(spec_ref: dict, ref) -> float:
    """The length a tracking error is judged against (module docstring)."""
    kind = spec_ref.get("type")
    if kind in ("circle", "dubins"):
        return float(spec_ref.get("radius", 1.0))
    return float(np.max(ref.v)) * LINE_SECONDS if ref is not None and len(ref.v) else 1.0


def design_warnings(exp) -> list[dict]:
    """The warnings of an experiment before it is integrated (module docstring)."""
    controller = exp.controller
    if getattr(controller, "type_name", "") != "lqr":
        return []
    from dde.simulate.run import initial_vector

    try:
        x0 = np.asarray(initial_vector(exp), float)[: exp.fos.nx]
    except Exception:  # noqa: BLE001 - the run itself reports an inconsistent start
        return []
    spec = exp.spec.get("controller") or {}
    out = []
    if getattr(controller, "ref", None) is not None:
        out += _start_offset(controller, spec, x0)
    out += _linearization(controller, spec)
    return out


def _num(v: float) -> str:
    """A coordinate for a message: 4 significant digits, round-off shown as 0."""
    return "0" if abs(v) < 1e-9 else f"{v:.4g}"


def _wrap(a: float) -> float:
    return float((a + math.pi) % (2 * math.pi) - math.pi)


def _start_offset(controller, spec: dict, x0: np.ndarray) -> list[dict]:
    names = list(controller.fos.state_names)
    xbar = np.asarray(controller.nominal.X[0], float)
    ref_spec = spec.get("reference") or {}
    scale = path_scale(ref_spec, controller.ref)
    at = {n: i for i, n in enumerate(names)}
    parts, fixes = [], []
    if "x" in at and "y" in at:
        dist = float(math.hypot(x0[at["x"]] - xbar[at["x"]], x0[at["y"]] - xbar[at["y"]]))
        if dist > OFFSET_FRACTION * scale:
            parts.append(f"{dist:.3g} m")
            fixes.append(f"x: {_num(xbar[at['x']])}, y: {_num(xbar[at['y']])}")
    if "theta" in at:
        dth = abs(_wrap(x0[at["theta"]] - xbar[at["theta"]]))
        if dth > HEADING_LIMIT:
            parts.append(f"{math.degrees(dth):.0f}°")
            fixes.append(f"theta: {_num(xbar[at['theta']])}")
    if "x_dot" in at and "y_dot" in at:
        v0 = x0[[at["x_dot"], at["y_dot"]]]
        vbar = xbar[[at["x_dot"], at["y_dot"]]]
        if np.linalg.norm(v0 - vbar) > np.linalg.norm(vbar) + VELOCITY_SLACK:
            parts.append(f"velocity ({v0[0]:.3g}, {v0[1]:.3g}) m/s against "
                         f"({vbar[0]:.3g}, {vbar[1]:.3g}) m/s")
            fixes.append("qdot: at rest or along the reference")
    if not parts:
        return []
    move = {"circle": "reference.phase (or center)", "line": "reference.start",
            "dubins": "reference.start"}.get(ref_spec.get("type"), "the reference")
    msg = (f"initial state {' and '.join(parts)} from the reference start (the path's "
           f"scale is {scale:.3g} m): set initial.q ({', '.join(fixes)}) or {move}")
    if ref_spec.get("type") == "circle" and "x" in at and "y" in at:
        c = np.asarray(ref_spec.get("center", [0.0, 0.0]), float)
        r = math.hypot(x0[at["x"]] - c[0], x0[at["y"]] - c[1])
        if r > 1e-9:
            a = math.atan2(x0[at["y"]] - c[1], x0[at["x"]] - c[0])
            msg += f" (phase: {a:.6g} starts the circle at the vehicle's bearing)"
    cyclic = _conserved_cyclic(controller, spec)
    if cyclic:
        which = "which enters" if len(cyclic) == 1 else "which enter"
        msg += (f"; the design also keeps {', '.join(cyclic)}, {which} a conserved "
                "uncontrollable mode of the linearization: an offset along it is never "
                "removed (the thesis specs leave it out: controller.exclude: [..., "
                f"{', '.join(cyclic)}])")
    return [_warning("start_offset", msg)]


def _designed(controller, spec: dict) -> list[int]:
    names = list(controller.fos.state_names)
    exclude = set(spec.get("exclude") or [])
    return [i for i, n in enumerate(names) if n not in exclude]


def _conserved_cyclic(controller, spec: dict) -> list[str]:
    """The designed states that no equation depends on (a zero column of A(0)) and that
    enter a conserved (μ = 0) uncontrollable functional w, wᵀ[A, B] = 0, of the designed
    states at the start; not the planar pose the reference prescribes (x, y, θ: the
    tracking needs them)."""
    import scipy.linalg as sla

    names = list(controller.fos.state_names)
    keep = _designed(controller, spec)
    A, B = np.asarray(controller.A_seq[0], float), np.asarray(controller.B_seq[0], float)
    As, Bs = A[np.ix_(keep, keep)], B[keep]
    scale = max(1.0, float(np.max(np.abs(As))) if As.size else 1.0)
    W = sla.null_space(np.hstack([As, Bs]).T, rcond=1e-9).T
    out = []
    for j, i in enumerate(keep):
        if names[i] in PLANAR_POSE:
            continue
        if np.all(np.abs(A[:, i]) <= 1e-12 * scale) and W.size and \
                np.max(np.abs(W[:, j])) > 0.05:
            out.append(names[i])
    return out


def _linearization(controller, spec: dict) -> list[dict]:
    names = list(controller.fos.state_names)
    A, B = np.asarray(controller.A_seq[0], float), np.asarray(controller.B_seq[0], float)
    K = np.asarray(controller.K[0], float)
    out = []
    ev, vec = np.linalg.eig(A - B @ K)
    tol = EIG_TOL * max(1.0, float(np.max(np.abs(ev))) if ev.size else 1.0)
    bad = [k for k in range(len(ev)) if ev[k].real > tol]
    if bad:
        k = max(bad, key=lambda k: ev[k].real)
        v = np.abs(vec[:, k])
        top = [names[i] for i in np.argsort(-v)[:3] if v[i] > 0.1 * v.max()]
        out.append(_warning("unstable_start", (
            f"the closed loop linearized at the start is unstable: eigenvalue(s) "
            f"{', '.join(f'{ev[k]:.3g}' for k in bad[:4])} (mode mostly {', '.join(top)}): "
            "the gains do not stabilize the nominal; change Q/R, exclude the states the "
            "design cannot steer (controller.exclude), or check the reference")))
    from dde.control.controllability import kalman_decomposition

    keep = _designed(controller, spec)
    try:
        dec = kalman_decomposition(A, B, exclude=[i for i in range(len(names))
                                                  if i not in keep] or None,
                                   state_names=names, tol=spec.get("tol"))
    except (ValueError, np.linalg.LinAlgError):
        return out
    mu = dec.uncontrollable_eigenvalues
    grow = [m for m in mu if m.real > tol]
    if grow:
        out.append(_warning("uncontrollable_unstable", (
            f"{len(grow)} uncontrollable mode(s) of the designed states grow at the start "
            f"(eigenvalue(s) {', '.join(f'{m:.3g}' for m in grow[:4])}): no gain can "
            "stabilize them; leave their states out (controller.exclude) or change the "
            "reference")))
    return out


def run_warnings(exp, row: dict) -> list[dict]:
    """The warnings of a tracking run after it ran: errors against the path's scale."""
    controller = exp.controller
    ref = getattr(controller, "ref", None)
    if getattr(controller, "type_name", "") != "lqr" or ref is None:
        return []
    ref_spec = (exp.spec.get("controller") or {}).get("reference") or {}
    scale = path_scale(ref_spec, ref)
    cross, end = row.get("max_cross_track_error"), row.get("endpoint_error")
    parts = []
    if isinstance(cross, float) and cross > scale:
        parts.append(f"max cross-track error {cross:.3g} m")
    if isinstance(end, float) and end > ENDPOINT_FRACTION * scale:
        parts.append(f"endpoint error {end:.3g} m")
    if not parts:
        return []
    return [_warning("diverged", (
        f"the closed loop did not track the reference: {' and '.join(parts)} on a path whose "
        f"scale is {scale:.3g} m; see the design-time warnings, start on the reference "
        "(initial.q) and check the design (controller.Q, R, exclude)"))]


def expectation_results(row: dict, expect: dict) -> tuple[list[str], list[str]]:
    """(met, missed) of ``outputs.expect`` (metric → upper bound, or {min, max}) against a
    summary ``row``, each as one line. A metric the row does not have is missed (with the
    closest name)."""
    import difflib

    met, missed = [], []
    for name, bound in (expect or {}).items():
        lo, hi = (bound.get("min"), bound.get("max")) if isinstance(bound, dict) else (
            None, bound)
        value = row.get(name)
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            close = difflib.get_close_matches(name, [k for k in row if isinstance(
                row[k], (int, float))], n=1, cutoff=0.6)
            missed.append(f"{name}: not in the summary"
                          + (f"; did you mean {close[0]!r}?" if close else ""))
            continue
        value = float(value)
        ok = not math.isnan(value) and (hi is None or value <= hi) and (
            lo is None or value >= lo)
        want = " and ".join(s for s in ((f"≥ {lo:g}" if lo is not None else ""),
                                        (f"≤ {hi:g}" if hi is not None else "")) if s)
        (met if ok else missed).append(f"{name} = {value:.6g} (expected {want})")
    return met, missed
