"""Linearization of a formulation's first-order system (thesis 3.27–3.31, 3.35–3.36).

The Jacobians A = ∂f/∂x and B = ∂f/∂u come from CasADi's AD of the same
expression the integrator uses (λ states of ``lambda_dot`` included); they are
built once and evaluated at many points with ``Function.map``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from dde.mechanics.formulations.base import FirstOrderSystem


class Linearizer:
    """A(x, u; p), B(x, u; p) of ẋ = f(x, u; p), compiled once."""

    def __init__(self, fos: FirstOrderSystem):
        if fos.kind != "ode":
            raise ValueError(f"cannot linearize the implicit {fos.formulation} formulation")
        self.fos = fos
        A = ca.jacobian(fos.rhs, fos.x)
        B = ca.jacobian(fos.rhs, fos.u)
        self._f = ca.Function("linearization", [fos.x, fos.u, fos.p], [fos.rhs, A, B])
        self._maps: dict[int, ca.Function] = {}

    def at(self, x, u, p) -> tuple[np.ndarray, np.ndarray]:
        _, A, B = self._f(x, u, p)
        return np.array(A), np.array(B)

    def along(self, X: np.ndarray, U: np.ndarray, p) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """f, A, B at every row of X, U: shapes (n, nx), (n, nx, nx), (n, nx, nu)."""
        n = X.shape[0]
        if n not in self._maps:
            self._maps[n] = self._f.map(n)
        F, A, B = self._maps[n](X.T, U.T, p)
        nx, nu = self.fos.nx, self.fos.nu
        A = np.array(A).reshape(nx, n, nx).transpose(1, 0, 2)
        B = np.array(B).reshape(nx, n, nu).transpose(1, 0, 2)
        return np.array(F).T, A, B
