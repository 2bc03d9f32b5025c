"""Plain numpy right-hand sides of the Chapter 2–4 systems, the benchmark baselines.

Hand-written from the thesis' equations (Baumgarte-stabilized, multipliers
solved per call with numpy), integrated with scipy's solve_ivp: what a
researcher would write without dde.
"""

from __future__ import annotations

import numpy as np


def pendulum_rhs(alpha=5.0, beta=5.0, m=1.0, g=9.81, length=1.0):
    """3.18–3.20: λ from the stabilized constraint, then ẍ, ÿ."""

    def f(t, s):
        x, y, u, v = s
        H = x * x + y * y - length**2
        Hd = 2 * (x * u + y * v)
        # Ḧ = 2(x ẍ + y ÿ) + 2(u² + v²); m ẍ = 2xλ, m ÿ = −m g + 2yλ
        lam = (-2 * (u * u + v * v) - 2 * alpha * Hd - beta**2 * H + 2 * y * g) / (
            4 * (x * x + y * y) / m
        )
        return np.array([u, v, 2 * x * lam / m, -g + 2 * y * lam / m])

    return f


def rolling_disk_rhs(gamma=5.0, m=1.0, r=1.0, J_theta=0.25, J_phi=0.5):
    M = np.diag([m, m, J_theta, J_phi])

    def f(t, s):
        x, y, th, ph, xd, yd, thd, phd = s
        c, sn = np.cos(th), np.sin(th)
        A = np.array([[1.0, 0.0, 0.0, -r * c], [0.0, 1.0, 0.0, -r * sn]])
        N = A @ s[4:]
        bias_dot = np.array([r * sn * thd * phd, -r * c * thd * phd])
        K = np.zeros((6, 6))
        K[:4, :4], K[:4, 4:], K[4:, :4] = M, -A.T, A
        rhs = np.concatenate([np.zeros(4), -bias_dot - gamma * N])
        qdd = np.linalg.solve(K, rhs)[:4]
        return np.concatenate([s[4:], qdd])

    return f


def wheel2d_flat_rhs(gamma=1.0, m=1.0, r0=1.0, k=100.0, g=9.81, mu=10.0, kp=100.0, kd=10.0,
                     w=0.5):
    """4.10–4.13 on flat ground with the PD law 4.16, θ_d = w t."""

    def f(t, s):
        x, th, r, xd, thd, rd = s
        tau = kp * (w * t - th) + kd * (w - thd)
        M = np.diag([m, m * r * r, 2 * m])
        bias = np.array(
            [0.0, 2 * m * r * rd * thd, m * g + k * (r - r0) + mu * rd - m * r * thd**2]
        )
        A = np.array([1.0, -r, 0.0])
        N = xd - r * thd
        Nd_bias = -rd * thd
        K = np.zeros((4, 4))
        K[:3, :3], K[:3, 3], K[3, :3] = M, -A, A
        rhs = np.concatenate([np.array([0.0, tau, 0.0]) - bias, [-Nd_bias - gamma * N]])
        qdd = np.linalg.solve(K, rhs)[:3]
        return np.concatenate([s[3:], qdd])

    return f
