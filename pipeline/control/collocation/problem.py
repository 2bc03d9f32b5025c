"""The optimal-control problem of direct collocation, its solution and the collocation
coefficients (Gauss–Legendre or Radau IIA): :class:`Problem`, :class:`Signal`,
:class:`Solution`, :func:`coefficients`, :func:`evaluate_table` (the decision signals'
piecewise polynomials), :func:`warm_start` (a solution as the next guess). The overview:
:mod:`dde.control.collocation`."""

from __future__ import annotations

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


