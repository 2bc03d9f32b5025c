"""Controllability tests and the Kalman controllability decomposition (thesis 3.37-3.43).

The controllability matrix (3.37) ``C = [B, AB, ..., A^{n-1} B]`` is the textbook test,
but a poor numerical one: its columns grow or shrink like powers of ``A``, and for the
15-state model of thesis Section 5.3 its singular values span more than twenty orders
of magnitude, so ``numpy.linalg.matrix_rank(ctrb(A, B))`` (relative tolerance
``max(shape) * eps``) returns an artefact. :func:`controllability_rank` therefore
offers

``"staircase"`` (default, preferred)
    The orthogonal controllability staircase (controllability Hessenberg form,
    Van Dooren 1981; SLICOT AB01ND): repeated SVDs of the sub-diagonal blocks of
    ``Z^T A Z``. Only orthogonal transformations are used, so the rank decisions are
    backward stable: the computed rank is exact for some ``(A + dA, B + dB)`` with
    ``|dA| ~ eps |A|``, ``|dB| ~ eps |B|``.
``"pbh"``
    Popov-Belevitch-Hautus test, ``rank [A - lambda I, B] = n`` for every eigenvalue.
``"scaled"``
    SVD rank of the controllability matrix of the diagonally balanced and normalized
    system (a heuristic; Krylov matrices are ill conditioned even when well scaled).
``"svd"``
    SVD rank of the raw matrix (3.37) with an explicit relative tolerance.

and always reports the naive rank beside the robust one (:class:`RankReport`).

:func:`kalman_decomposition` builds the decomposition (3.38-3.42) on an *orthonormal*
basis ``P = [X Y]`` from the staircase, so ``P^{-1} = P^T`` (3.39), optionally on a
subset of the states (for instance leaving the multiplier integrators ``lambda_i`` out
of the design, docs/errata.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np

from dde.control.lqr import LQRResult, _as_matrix, _check_AB, lqr

__all__ = [
    "DirectionName",
    "KalmanDecomposition",
    "RankReport",
    "controllability_rank",
    "ctrb",
    "default_tolerance",
    "kalman_decomposition",
    "uncontrollable_directions",
]

_EPS = np.finfo(float).eps
_TINY = np.finfo(float).tiny

Method = Literal["staircase", "svd", "pbh", "scaled"]


def ctrb(A: Any, B: Any) -> np.ndarray:
    """Controllability matrix ``[B, AB, A^2 B, ..., A^{n-1} B]`` (thesis 3.37).

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)

    Returns
    -------
    ndarray, shape (n, n * m)
    """
    A, B = _check_AB(A, B)
    n = A.shape[0]
    blocks = [B]
    for _ in range(1, n):
        blocks.append(A @ blocks[-1])
    return np.hstack(blocks) if n else np.zeros((0, 0))


def default_tolerance(method: str, n: int, m: int = 1) -> float:
    """Default relative tolerance of :func:`controllability_rank` for ``method``.

    * ``"staircase"``: ``n * max(n, 10) * eps`` (about ``5e-14`` for n = 15; SLICOT
      uses ``n^2 eps``), compared with ``|B|_2`` for the first block and with
      ``|A|_2`` for the following ones;
    * ``"pbh"``: ``sqrt(eps)`` (about ``1.5e-8``), compared with the largest singular
      value of ``[A - mu I, B |A|/|B|]`` (the eigenvalue ``mu`` itself is only accurate
      to roughly ``eps |A| cond``, hence the looser value);
    * ``"svd"``, ``"scaled"``: ``max(n, n m) * eps`` relative to the largest singular
      value (numpy's default for ``matrix_rank``).
    """
    if method == "staircase":
        return n * max(n, 10) * _EPS
    if method == "pbh":
        return float(np.sqrt(_EPS))
    if method in ("svd", "scaled"):
        return max(n, n * m, 1) * _EPS
    raise ValueError(f"unknown method {method!r}; valid: staircase, svd, pbh, scaled")


@dataclass(frozen=True)
class RankReport:
    """Outcome of :func:`controllability_rank`.

    Attributes
    ----------
    method : str
        ``"staircase"``, ``"svd"``, ``"pbh"`` or ``"scaled"``.
    rank : int
        Dimension of the controllable subspace according to ``method``.
    n : int
        Number of states.
    tol : float
        Relative tolerance used: a decision value counts as nonzero iff ``> tol``.
    singular_values : ndarray
        Singular values of the raw controllability matrix (3.37), largest first.
    naive_rank : int
        ``numpy.linalg.matrix_rank(ctrb(A, B))`` with numpy's default tolerance.
    naive_threshold : float
        numpy's absolute threshold, ``sigma_max * max(n, n m) * eps``.
    decision_values : tuple of ndarray
        The dimensionless numbers the rank was decided on, one array per step:
        staircase, the singular values of each block divided by ``|B|`` (first block)
        or ``|A|``; pbh, the singular values of ``[A - mu I, B']`` for each eigenvalue
        cluster divided by the largest; svd/scaled, the singular values of the
        (scaled) controllability matrix divided by the largest.
    block_sizes : tuple of int or None
        Staircase block sizes (their sum is the rank); None for other methods.
    uncontrollable_eigenvalues : ndarray or None
        Eigenvalues of the uncontrollable part (staircase: of ``Abar_22``; pbh: the
        eigenvalue clusters that failed the test, repeated by their deficiency).
    balanced : bool
        Whether a diagonal (power-of-two) state scaling was applied first.
    """

    method: str
    rank: int
    n: int
    tol: float
    singular_values: np.ndarray
    naive_rank: int
    naive_threshold: float
    decision_values: tuple[np.ndarray, ...]
    block_sizes: tuple[int, ...] | None = None
    uncontrollable_eigenvalues: np.ndarray | None = None
    balanced: bool = False

    @property
    def controllable(self) -> bool:
        """True if ``rank == n``."""
        return self.rank == self.n

    @property
    def smallest_accepted(self) -> float:
        """Smallest decision value above ``tol`` (inf if none)."""
        vals = np.concatenate([np.ravel(v) for v in self.decision_values] + [np.zeros(0)])
        acc = vals[vals > self.tol]
        return float(acc.min()) if acc.size else float("inf")

    @property
    def largest_rejected(self) -> float:
        """Largest decision value at or below ``tol`` (0 if none).

        Together with :attr:`smallest_accepted` this is the gap the rank decision was
        made across: a rank is trustworthy when the gap spans several decades.
        """
        vals = np.concatenate([np.ravel(v) for v in self.decision_values] + [np.zeros(0)])
        rej = vals[vals <= self.tol]
        return float(rej.max()) if rej.size else 0.0

    @property
    def dynamic_range(self) -> float:
        """``sigma_max / sigma_min`` of the raw controllability matrix (inf if singular)."""
        s = self.singular_values
        if s.size == 0 or s[-1] == 0:
            return float("inf")
        return float(s[0] / s[-1])

    def __str__(self) -> str:
        decades = np.log10(self.dynamic_range) if np.isfinite(self.dynamic_range) else np.inf
        return (
            f"controllability rank {self.rank}/{self.n} ({self.method}, tol {self.tol:.2g}, "
            f"gap {self.smallest_accepted:.2g} > tol >= {self.largest_rejected:.2g}); "
            f"naive matrix_rank {self.naive_rank}; raw singular values span "
            f"{decades:.1f} decades"
        )


# ----------------------------------------------------------------------------------------
# numerical kernels
# ----------------------------------------------------------------------------------------


class _Staircase(NamedTuple):
    Z: np.ndarray  # orthogonal n x n, first c columns span the controllable subspace
    c: int
    blocks: tuple[int, ...]
    decision: tuple[np.ndarray, ...]


def _staircase(A: np.ndarray, B: np.ndarray, tol: float) -> _Staircase:
    """Orthogonal controllability staircase of ``(A, B)``.

    Finds an orthogonal ``Z`` with ``Z^T B = [B_1; 0]`` and ``Z^T A Z`` block upper
    Hessenberg, ``[[A_11, A_12, ...], [A_21, A_22, ...], [0, A_32, ...], ...]``, each
    sub-diagonal block ``A_{k+1,k}`` of full row rank; the blocks end when the next
    sub-diagonal block is negligible. Block ranks are decided by SVD: singular values
    ``> tol |B|_2`` (first block) or ``> tol |A|_2`` (following blocks).
    """
    n, m = B.shape
    Z = np.eye(n)
    normA = float(np.linalg.norm(A, 2)) if n else 0.0
    normB = float(np.linalg.norm(B, 2)) if B.size else 0.0
    if n == 0 or normB == 0.0:
        return _Staircase(Z, 0, (), (np.zeros(min(n, m)),))
    U, s, _ = np.linalg.svd(B, full_matrices=True)
    rel = s / normB
    r = int(np.count_nonzero(rel > tol))
    decision = [rel]
    blocks = [r]
    Z = U
    Aw = U.T @ A @ U
    c = prev = r
    while 0 < c < n and normA > 0.0:
        sub = Aw[c:, c - prev : c]
        U2, s2, _ = np.linalg.svd(sub, full_matrices=True)
        rel = s2 / normA
        decision.append(rel)
        r = int(np.count_nonzero(rel > tol))
        if r == 0:
            break
        Z[:, c:] = Z[:, c:] @ U2
        Aw[c:, :] = U2.T @ Aw[c:, :]
        Aw[:, c:] = Aw[:, c:] @ U2
        blocks.append(r)
        c += r
        prev = r
    return _Staircase(Z, c, tuple(blocks), tuple(decision))


def _balance(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Diagonal similarity ``D^{-1} A D``, ``D^{-1} B E`` balancing ``[[A, B], [0, 0]]``.

    Uses LAPACK's ``gebal`` (powers of two, so exact) through
    :func:`scipy.linalg.matrix_balance`; returns the balanced pair and ``diag(D)``.
    Controllability is invariant under state and input scaling.
    """
    import scipy.linalg as sla  # lazy: scipy costs 0.3 s of every CLI start

    n, m = B.shape
    Maug = np.zeros((n + m, n + m))
    Maug[:n, :n] = A
    Maug[:n, n:] = B
    _, (scale, _) = sla.matrix_balance(Maug, permute=False, separate=True)
    d, e = scale[:n], scale[n:]
    return A * (d[None, :] / d[:, None]), B * (e[None, :] / d[:, None]), d


def _clusters(values: np.ndarray, radius: float) -> list[np.ndarray]:
    """Single-linkage clusters of complex numbers closer than ``radius``."""
    k = values.size
    parent = list(range(k))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    dist = np.abs(values[:, None] - values[None, :])
    for i in range(k):
        for j in range(i + 1, k):
            if dist[i, j] <= radius:
                parent[find(i)] = find(j)
    groups: dict[int, list[int]] = {}
    for i in range(k):
        groups.setdefault(find(i), []).append(i)
    return [np.array(g) for g in groups.values()]


def _pbh(
    A: np.ndarray, B: np.ndarray, tol: float, cluster_tol: float
) -> tuple[int, tuple[np.ndarray, ...], np.ndarray]:
    """PBH test; returns (rank, decision values, uncontrollable eigenvalues)."""
    n = A.shape[0]
    normA = float(np.linalg.norm(A, 2))
    normB = float(np.linalg.norm(B, 2)) if B.size else 0.0
    if n == 0:
        return 0, (), np.zeros(0, dtype=complex)
    eigs = np.linalg.eigvals(A)
    if normB == 0.0:
        return 0, (np.zeros(n),), eigs
    Bs = B * ((normA if normA > 0 else 1.0) / normB)
    decision = []
    uncontrollable: list[complex] = []
    deficiency_total = 0
    for idx in _clusters(eigs, cluster_tol * max(normA, _TINY)):
        mu = complex(np.mean(eigs[idx]))
        if abs(mu.imag) <= cluster_tol * max(normA, _TINY):
            mu = complex(mu.real, 0.0)
        Mx = np.hstack([A - mu * np.eye(n), Bs])
        s = np.linalg.svd(Mx, compute_uv=False)
        rel = s / s[0] if s[0] > 0 else s
        decision.append(rel)
        # geometric deficiency, at most the size of the cluster
        deficiency = min(n - int(np.count_nonzero(rel > tol)), idx.size)
        deficiency_total += deficiency
        uncontrollable.extend([mu] * deficiency)
    return n - deficiency_total, tuple(decision), np.array(uncontrollable, dtype=complex)


def controllability_rank(
    A: Any,
    B: Any,
    method: Method = "staircase",
    tol: float | None = None,
    *,
    balance: bool | None = None,
    cluster_tol: float = 1e-4,
) -> RankReport:
    """Numerically sound controllability rank, reported beside the naive one.

    The system is fully state controllable iff the controllability matrix (3.37) has
    rank n; in general its rank is the dimension c of the controllable subspace
    (3.38).

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    method : {"staircase", "svd", "pbh", "scaled"}
        ``"staircase"`` (default): orthogonal controllability staircase, backward
        stable; ``"pbh"``: Popov-Belevitch-Hautus eigenvalue test; ``"scaled"``: SVD
        rank of the controllability matrix of the balanced system with ``A``, ``B``
        normalized to unit norm; ``"svd"``: SVD rank of the raw matrix (3.37).
    tol : float, optional
        Relative tolerance (dimensionless); default :func:`default_tolerance`.
    balance : bool, optional
        For ``"staircase"`` and ``"pbh"``: apply the diagonal power-of-two state
        scaling of ``"scaled"`` first (rank-preserving). Default: True for ``"pbh"``
        (eigenvalues of a badly scaled matrix are inaccurate, and the test needs them),
        False for ``"staircase"`` (so that the rank is that of
        :func:`kalman_decomposition`, which keeps an orthonormal basis of the original
        coordinates); balancing the staircase helps when the state scaling is so
        uneven that couplings drop below ``eps |A|``.
    cluster_tol : float
        ``"pbh"`` only: eigenvalues closer than ``cluster_tol * |A|_2`` are treated as
        one multiple eigenvalue (Jordan blocks split under rounding by roughly
        ``eps^(1/k)``) and tested once at their mean.

    Returns
    -------
    RankReport

    Notes
    -----
    Tolerances (defaults of :func:`default_tolerance`):

    * staircase: ``tol = n max(n, 10) eps``; the first block keeps the singular values
      of ``B`` above ``tol |B|_2``, each following block those of the sub-diagonal
      block of the transformed ``A`` above ``tol |A|_2``. Scaling ``B`` by a constant
      does not change the result.
    * pbh: ``tol = sqrt(eps)`` relative to the largest singular value of
      ``[A - mu I, B |A|/|B|]``. The count ``n - rank`` per eigenvalue is its
      *geometric* deficiency, so the PBH rank equals c when the uncontrollable
      eigenvalues are semisimple and is an upper bound of c otherwise.
    * svd / scaled: ``tol = max(n, n m) eps`` relative to ``sigma_max``.

    The staircase is the method to trust; :attr:`RankReport.smallest_accepted` and
    :attr:`RankReport.largest_rejected` show how clear-cut the decision was.
    """
    A, B = _check_AB(A, B)
    n, m = B.shape
    if method not in ("staircase", "svd", "pbh", "scaled"):
        raise ValueError(f"unknown method {method!r}; valid: staircase, svd, pbh, scaled")
    if tol is None:
        tol = default_tolerance(method, n, m)
    tol = float(tol)
    if not tol > 0:
        raise ValueError(f"tol must be positive, got {tol}")
    C = ctrb(A, B)
    s_raw = np.linalg.svd(C, compute_uv=False) if C.size else np.zeros(0)
    naive_threshold = float(s_raw[0] * max(C.shape) * _EPS) if s_raw.size else 0.0
    naive_rank = int(np.linalg.matrix_rank(C)) if C.size else 0

    if balance is None:
        balance = method == "pbh"
    Aw, Bw = (A, B)
    if method == "scaled" or balance:
        Aw, Bw, _ = _balance(A, B) if n else (A, B, None)

    blocks = None
    unc = None
    if method == "staircase":
        st = _staircase(Aw, Bw, tol)
        rank, decision, blocks = st.c, st.decision, st.blocks
        A22 = (st.Z.T @ Aw @ st.Z)[st.c :, st.c :]
        unc = np.linalg.eigvals(A22) if A22.size else np.zeros(0, dtype=complex)
    elif method == "pbh":
        rank, decision, unc = _pbh(Aw, Bw, tol, cluster_tol)
    else:
        if method == "scaled":
            nA = np.linalg.norm(Aw, 2)
            nB = np.linalg.norm(Bw, 2)
            Aw = Aw / nA if nA > 0 else Aw
            Bw = Bw / nB if nB > 0 else Bw
            s = np.linalg.svd(ctrb(Aw, Bw), compute_uv=False) if C.size else np.zeros(0)
        else:
            s = s_raw
        rel = s / s[0] if s.size and s[0] > 0 else np.zeros_like(s)
        rank = int(np.count_nonzero(rel > tol))
        decision = (rel,)
    return RankReport(
        method=method,
        rank=int(rank),
        n=n,
        tol=tol,
        singular_values=s_raw,
        naive_rank=naive_rank,
        naive_threshold=naive_threshold,
        decision_values=tuple(decision),
        block_sizes=blocks,
        uncontrollable_eigenvalues=unc,
        balanced=bool(method == "scaled" or balance),
    )


# ----------------------------------------------------------------------------------------
# Kalman decomposition
# ----------------------------------------------------------------------------------------


def _select_states(
    n: int,
    states: Sequence[int | str] | np.ndarray | None,
    exclude: Sequence[int | str] | np.ndarray | None,
    state_names: Sequence[str] | None,
) -> np.ndarray:
    """Sorted indices of the states kept for the design.

    ``states`` (indices, names or a boolean mask) selects them; ``exclude`` removes
    some (default: none). Names need ``state_names``.
    """
    if state_names is not None and len(state_names) != n:
        raise ValueError(f"state_names has {len(state_names)} entries, the system {n} states")

    def to_index(sel: Any, what: str) -> np.ndarray:
        arr = np.asarray(sel)
        if arr.dtype == bool:
            if arr.shape != (n,):
                raise ValueError(f"{what} boolean mask must have length {n}")
            return np.flatnonzero(arr)
        out = []
        for item in np.ravel(arr).tolist():
            if isinstance(item, str):
                if state_names is None:
                    raise ValueError(f"{what} names a state ({item!r}) but no state_names")
                if item not in state_names:
                    raise ValueError(f"{what}: unknown state {item!r}; valid: {list(state_names)}")
                out.append(list(state_names).index(item))
            else:
                idx = int(item)
                if not -n <= idx < n:
                    raise ValueError(f"{what}: state index {idx} out of range for n = {n}")
                out.append(idx % n)
        return np.array(out, dtype=int)

    keep = np.arange(n) if states is None else np.unique(to_index(states, "states"))
    if exclude is not None:
        keep = np.setdiff1d(keep, to_index(exclude, "exclude"))
    if keep.size == 0:
        raise ValueError("no states left to decompose")
    return keep


class DirectionName(NamedTuple):
    """A named uncontrollable direction (a column of ``Y``).

    Attributes
    ----------
    name : str
        The state with the largest weight.
    components : tuple of (str, float)
        The largest components (state name, signed weight), by decreasing magnitude.
    label : str
        Readable form, e.g. ``"0.99 lambda1 - 0.12 z"``.
    """

    name: str
    components: tuple[tuple[str, float], ...]
    label: str


@dataclass(frozen=True, eq=False)
class KalmanDecomposition:
    """Kalman controllability decomposition on an orthonormal basis (thesis 3.38-3.42).

    With the decomposed states ``xs = x[states]`` and ``P = [X Y]`` orthonormal
    (``X`` spans the controllable subspace, 3.38), ``P^{-1} = P^T = [M; N]`` (3.39),

    ``Abar = P^T A_s P = [[M A X, M A Y], [0, N A Y]]``,
    ``Bbar = P^T B_s = [M B; 0]`` (3.40, with the erratum ``Bbar = P^{-1} B``),

    and the controllable subsystem is ``z' = Atilde z + Btilde u`` with
    ``Atilde = M A X``, ``Btilde = M B`` (3.41). ``X`` comes from the staircase, so
    ``Atilde`` is block upper Hessenberg; ``Y`` is rotated (within its span) to be as
    close as possible to state axes, which makes the uncontrollable directions easy to
    name.

    Attributes
    ----------
    A, B : ndarray
        The full system (``n_full`` states, ``m`` inputs).
    states : ndarray of int
        Indices of the decomposed states in the full state; the others are excluded
        from the design and get zero gain.
    P : ndarray, shape (n, n)
        Orthonormal ``[X Y]``.
    c : int
        Controllable dimension.
    Abar, Bbar, Atilde, Btilde : ndarray
        As above.
    tol : float
        Staircase relative tolerance used.
    block_sizes : tuple of int
        Staircase block sizes.
    state_names : tuple of str or None
        Names of the full state, if given.
    """

    A: np.ndarray
    B: np.ndarray
    states: np.ndarray
    P: np.ndarray
    c: int
    Abar: np.ndarray
    Bbar: np.ndarray
    tol: float
    block_sizes: tuple[int, ...]
    state_names: tuple[str, ...] | None = None

    # --- the pieces of 3.38-3.41 -------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of decomposed states."""
        return self.P.shape[0]

    @property
    def n_full(self) -> int:
        """Number of states of the full system."""
        return self.A.shape[0]

    @property
    def m(self) -> int:
        """Number of inputs."""
        return self.B.shape[1]

    @property
    def excluded(self) -> np.ndarray:
        """Indices of the states left out of the decomposition."""
        return np.setdiff1d(np.arange(self.n_full), self.states)

    @property
    def X(self) -> np.ndarray:
        """Orthonormal basis of the controllable subspace, n x c (3.38)."""
        return self.P[:, : self.c]

    @property
    def Y(self) -> np.ndarray:
        """Orthonormal complement, n x (n - c) (3.38)."""
        return self.P[:, self.c :]

    @property
    def Pinv(self) -> np.ndarray:
        """``P^{-1} = P^T`` (3.39)."""
        return self.P.T

    @property
    def M(self) -> np.ndarray:
        """Upper block of ``P^{-1}``, c x n (3.39)."""
        return self.X.T

    @property
    def N(self) -> np.ndarray:
        """Lower block of ``P^{-1}``, (n - c) x n (3.39)."""
        return self.Y.T

    @property
    def Atilde(self) -> np.ndarray:
        """Controllable subsystem matrix ``M A X`` (3.41)."""
        return self.Abar[: self.c, : self.c]

    @property
    def Btilde(self) -> np.ndarray:
        """Controllable subsystem input matrix ``M B`` (3.41)."""
        return self.Bbar[: self.c]

    @property
    def A_sub(self) -> np.ndarray:
        """The decomposed block ``A[states][:, states]``."""
        return self.A[np.ix_(self.states, self.states)]

    @property
    def B_sub(self) -> np.ndarray:
        """The decomposed block ``B[states]``."""
        return self.B[self.states]

    @property
    def residual(self) -> tuple[float, float]:
        """``(|Abar_21|_2, |Bbar_2|_2)``: how far from exact the block structure is."""
        a21 = self.Abar[self.c :, : self.c]
        b2 = self.Bbar[self.c :]
        return (
            float(np.linalg.norm(a21, 2)) if a21.size else 0.0,
            float(np.linalg.norm(b2, 2)) if b2.size else 0.0,
        )

    @property
    def controllable_eigenvalues(self) -> np.ndarray:
        """Open-loop eigenvalues of ``Atilde``."""
        return np.linalg.eigvals(self.Atilde) if self.c else np.zeros(0, dtype=complex)

    @property
    def uncontrollable_eigenvalues(self) -> np.ndarray:
        """Eigenvalues of ``N A Y``; no feedback can move them."""
        A22 = self.Abar[self.c :, self.c :]
        return np.linalg.eigvals(A22) if A22.size else np.zeros(0, dtype=complex)

    # --- using it -----------------------------------------------------------------------
    def lift_gain(self, Ktilde: Any) -> np.ndarray:
        """Gain of the full system from a gain of the controllable subsystem (3.42).

        ``K_s = [Ktilde, 0] P^{-1} = Ktilde M`` on the decomposed states, and zero
        columns for the excluded states, so ``u = -K x`` (3.43).

        Parameters
        ----------
        Ktilde : array_like, shape (m, c)

        Returns
        -------
        ndarray, shape (m, n_full)
        """
        Kt = np.asarray(Ktilde, dtype=float)
        if Kt.ndim == 1 and self.m == 1:
            Kt = Kt.reshape(1, -1)
        if Kt.shape != (self.m, self.c):
            raise ValueError(f"Ktilde must be {self.m}x{self.c}, got shape {Kt.shape}")
        K = np.zeros((self.m, self.n_full))
        K[:, self.states] = Kt @ self.M
        return K

    def project(self, x: Any) -> np.ndarray:
        """Controllable coordinates ``z = M x[states]`` of a full state (or states on
        the last axis)."""
        x = np.asarray(x, dtype=float)
        return x[..., self.states] @ self.X

    def _sub_weight(self, Q: Any) -> np.ndarray:
        Q = _as_matrix("Q", Q)
        if Q.shape == (self.n_full, self.n_full):
            return Q[np.ix_(self.states, self.states)]
        if Q.shape == (self.n, self.n):
            return Q
        raise ValueError(
            f"Q must be {self.n_full}x{self.n_full} (full) or {self.n}x{self.n} "
            f"(decomposed states), got shape {Q.shape}"
        )

    def lqr(self, Q: Any, R: Any) -> LQRResult:
        """LQR designed on the controllable subsystem and lifted back (3.41-3.42, 3.48).

        The state weight of the subsystem is ``Qtilde = X^T Q_s X`` (the cost of
        ``x_s = X z``). The lifted gain does not depend on the choice of orthonormal
        basis ``X`` and is zero on the directions ``Y`` and on the excluded states.

        Parameters
        ----------
        Q : array_like
            Full (n_full x n_full) or decomposed-state (n x n) state weight.
        R : array_like, shape (m, m)

        Returns
        -------
        LQRResult
            ``K`` (m x n_full, lifted), ``S`` (n_full x n_full, ``X Stilde X^T`` on the
            decomposed states, zero elsewhere), ``E`` closed-loop eigenvalues of the
            controllable subsystem.
        """
        Qs = self._sub_weight(Q)
        X = self.X
        S = np.zeros((self.n_full, self.n_full))
        if self.c == 0:
            _as_matrix("R", R)
            return LQRResult(np.zeros((self.m, self.n_full)), S, np.zeros(0, dtype=complex))
        Kt, St, E = lqr(self.Atilde, self.Btilde, X.T @ Qs @ X, R)
        S[np.ix_(self.states, self.states)] = X @ St @ X.T
        return LQRResult(self.lift_gain(Kt), S, E)

    def uncontrollability_weights(self) -> dict[str, float]:
        """Basis-independent weight of each decomposed state in the uncontrollable
        complement: the row norms of ``Y`` (1: the state axis is orthogonal to the
        controllable subspace; 0: it lies in it)."""
        names = self._names()
        w = np.linalg.norm(self.Y, axis=1) if self.c < self.n else np.zeros(self.n)
        return {names[i]: float(w[i]) for i in range(self.n)}

    def uncontrollable_directions(
        self, state_names: Sequence[str] | None = None, top: int = 3, min_weight: float = 0.1
    ) -> list[DirectionName]:
        """Name the uncontrollable directions; see :func:`uncontrollable_directions`."""
        return uncontrollable_directions(self, state_names, top=top, min_weight=min_weight)

    def _names(self, state_names: Sequence[str] | None = None) -> list[str]:
        names = state_names if state_names is not None else self.state_names
        if names is None:
            names = [f"x{i}" for i in range(self.n_full)]
        if len(names) != self.n_full:
            raise ValueError(f"state_names needs {self.n_full} entries, got {len(names)}")
        return [str(names[i]) for i in self.states]


def _align_complement(Y: np.ndarray) -> np.ndarray:
    """Rotate the orthonormal ``Y`` within its span to lie close to state axes.

    A column-pivoted QR of ``Y^T`` picks the k state axes best represented in
    ``span(Y)``; the orthogonal Procrustes rotation then makes ``Y Q`` the orthonormal
    basis of the same span closest to those axes. Columns are ordered by axis index.
    """
    import scipy.linalg as sla  # lazy: scipy costs 0.3 s of every CLI start

    k = Y.shape[1]
    if k == 0:
        return Y
    _, _, piv = sla.qr(Y.T, mode="economic", pivoting=True)
    axes = np.sort(piv[:k])
    U, _, Vt = np.linalg.svd(Y[axes, :].T)
    return Y @ (U @ Vt)


def kalman_decomposition(
    A: Any,
    B: Any,
    tol: float | None = None,
    *,
    states: Sequence[int | str] | np.ndarray | None = None,
    exclude: Sequence[int | str] | np.ndarray | None = None,
    state_names: Sequence[str] | None = None,
) -> KalmanDecomposition:
    """Kalman controllability decomposition (thesis 3.38-3.41) on an orthonormal basis.

    Parameters
    ----------
    A : array_like, shape (n_full, n_full)
    B : array_like, shape (n_full, m)
    tol : float, optional
        Relative rank tolerance of the staircase (see :func:`controllability_rank`);
        default ``n max(n, 10) eps``.
    states : sequence of int or str, or boolean mask, optional
        Decompose only these states (the sub-block ``A[states][:, states]``,
        ``B[states]``); default all.
    exclude : sequence of int or str, optional
        States to leave out (e.g. the multiplier integrators ``lambda_i``).
    state_names : sequence of str, optional
        Names of the full state, for ``states``/``exclude`` by name and for
        :func:`uncontrollable_directions`.

    Returns
    -------
    KalmanDecomposition

    Notes
    -----
    Leaving states out designs on the sub-block as if the excluded states were
    exogenous: their coupling ``A[states, excluded]`` into the design is ignored, and
    :meth:`KalmanDecomposition.lift_gain` puts zero gain on them. Feeding back the
    multiplier integrators ``lambda`` produces steady tracking offsets (docs/errata.md,
    Section 5.3), which is the reason to offer this; check the closed loop of the full
    system, ``eig(A - B K)``, afterwards.

    The thesis takes ``X`` as linearly independent columns of the controllability
    matrix (3.38) and any ``Y`` making ``P`` nonsingular; the orthonormal choice here
    spans the same subspace (so the lifted LQR gain is the same) but is numerically
    sound and gives ``P^{-1} = P^T``.
    """
    A, B = _check_AB(A, B)
    n_full = A.shape[0]
    keep = _select_states(n_full, states, exclude, state_names)
    As = A[np.ix_(keep, keep)]
    Bs = B[keep]
    n = keep.size
    if tol is None:
        tol = default_tolerance("staircase", n, B.shape[1])
    st = _staircase(As, Bs, float(tol))
    P = st.Z.copy()
    P[:, st.c :] = _align_complement(P[:, st.c :])
    return KalmanDecomposition(
        A=A,
        B=B,
        states=keep,
        P=P,
        c=st.c,
        Abar=P.T @ As @ P,
        Bbar=P.T @ Bs,
        tol=float(tol),
        block_sizes=st.blocks,
        state_names=tuple(state_names) if state_names is not None else None,
    )


def uncontrollable_directions(
    decomposition: KalmanDecomposition,
    state_names: Sequence[str] | None = None,
    top: int = 3,
    min_weight: float = 0.1,
) -> list[DirectionName]:
    """Name the uncontrollable directions (columns of ``Y``) by their largest components.

    Parameters
    ----------
    decomposition : KalmanDecomposition
    state_names : sequence of str, optional
        Names of the full state (default: those given to the decomposition, else
        ``x0, x1, ...``).
    top : int
        At most this many components per direction.
    min_weight : float
        Keep components with ``|weight| >= min_weight * max |weight|`` of the column.

    Returns
    -------
    list of DirectionName
        One per column of ``Y``, ordered by the state axis each is closest to.

    Notes
    -----
    ``Y`` is only defined up to a rotation within its span; the decomposition picks the
    rotation closest to state axes, so an uncontrollable state axis (for example a
    multiplier integrator) appears as a column with a single weight near 1. The
    rotation-independent measure is
    :meth:`KalmanDecomposition.uncontrollability_weights`.
    """
    names = decomposition._names(state_names)
    out = []
    Y = decomposition.Y
    for j in range(Y.shape[1]):
        col = Y[:, j]
        order = np.argsort(-np.abs(col), kind="stable")
        big = np.abs(col[order[0]])
        comps = tuple(
            (names[i], float(col[i])) for i in order[:top] if abs(col[i]) >= min_weight * big
        )
        sign = 1.0 if comps[0][1] >= 0 else -1.0
        parts = []
        for k, (nm, w) in enumerate(comps):
            w = sign * w
            if k == 0:
                parts.append(f"{w:.2g} {nm}")
            else:
                parts.append(f"{'+' if w >= 0 else '-'} {abs(w):.2g} {nm}")
        out.append(DirectionName(comps[0][0], comps, " ".join(parts)))
    return out
