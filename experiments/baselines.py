"""Reference implementations of the standard closed loop outside JAX, for benchmarking.

The same closed loop as ``hoopjax.simulation.vector_field`` (plant of
Section III, regularized geometric PID with the corrected sign, fixed-point
reference), written once as scalar-or-array NumPy code so that it runs
(a) vectorized over a batch with NumPy, (b) per rollout under scipy's
``solve_ivp``, and (c) compiled by numba inside a parallel kernel.
Not part of the library; tests check it against hoopjax.
"""

from __future__ import annotations

import numpy as np

try:  # numba is optional (pip install -e ".[bench]")
    import numba
except ImportError:  # pragma: no cover
    numba = None


def closed_loop_rhs(o, w, th, wa, oi, m_h, I_h, r, m_a, I_a, l, g, beta, nom, kp, kd, ki, o_ref):
    """(o', omega', theta_a', omega_a', o_int'); ``nom`` = nominal (m_h, I_h, r, m_a, I_a, l, g)."""
    s, c = np.sin(th), np.cos(th)
    # Controller, nominal parameters only.
    qm_h, qI_h, qr, qm_a, qI_a, ql, qg = nom
    qJ = qI_a + qm_a * ql * ql
    qk = qm_a * qr * ql
    qI = qI_h + (qm_h + qm_a) * qr * qr - qk * qk / qJ * c * c
    qIp = qk * qk / qJ * 2.0 * s * c
    o_e = o - o_ref
    w_e = w
    oi_dot = -o_e - qIp / (2.0 * qI) * wa * oi
    tau_pid = -qI * (kp * -o_e + kd * w_e + ki * oi)
    tau_g0 = -(qm_a * qm_a * qr * ql * ql * qg / qJ) * c * s
    tau_u = -0.5 * qIp * wa * w_e + qk * s * wa * wa - tau_g0 + tau_pid
    tau = tau_u / ((qJ - qk * c) / qJ)
    # Plant, true parameters.
    J = I_a + m_a * l * l
    k = m_a * r * l
    M = m_h + m_a
    inertia = I_h + M * r * r - k * k / J * c * c
    sb = np.sin(th + beta)
    tg = r * M * g * np.sin(beta) - (m_a * m_a * r * l * l * g / J) * c * sb
    tga = k * c / J * tg - inertia * m_a * g * l * sb / J
    imap = (J - k * c) / J
    B = k * c / J - inertia / (J - k * c)
    tu = imap * tau
    w_dot = (-k * s * wa * wa + tg + tu) / inertia
    wa_dot = (-(k * k) / J * s * c * wa * wa + tga + B * tu) / inertia
    return -r * w, w_dot, wa, wa_dot, oi_dot


def rk4_numpy(params: dict, x0, dt: float, steps: int, nominal, gains, o_ref=1.0):
    """Vectorized over the batch with NumPy; a Python loop over time steps."""
    p = [params[k] for k in ("m_h", "I_h", "r", "m_a", "I_a", "l", "g", "beta")]
    y = [np.array(v, dtype=float) for v in x0]

    def f(state):
        return closed_loop_rhs(*state, *p, nominal, *gains, o_ref)

    for _ in range(steps):
        k1 = f(y)
        k2 = f([a + 0.5 * dt * b for a, b in zip(y, k1, strict=True)])
        k3 = f([a + 0.5 * dt * b for a, b in zip(y, k2, strict=True)])
        k4 = f([a + dt * b for a, b in zip(y, k3, strict=True)])
        y = [a + dt / 6.0 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(y, k1, k2, k3, k4, strict=True)]
    return np.stack(y)


def solve_ivp_one(params_row, x0, T: float, nominal, gains, o_ref=1.0, rtol=1e-6, atol=1e-9):
    """One rollout with scipy's adaptive RK45."""
    from scipy.integrate import solve_ivp

    def rhs(t, y):
        return np.array(closed_loop_rhs(*y, *params_row, nominal, *gains, o_ref))

    sol = solve_ivp(rhs, (0.0, T), np.asarray(x0, float), method="RK45", rtol=rtol, atol=atol)
    return sol.y[:, -1], sol.nfev


def make_numba_kernel():
    """A parallel (prange over rollouts) compiled RK4 kernel of the same closed loop, float64."""
    if numba is None:
        return None
    inline = numba.njit(inline="always")
    rhs = inline(closed_loop_rhs)

    @inline
    def f(y, p, nom, gains, o_ref):
        return rhs(y[0], y[1], y[2], y[3], y[4], p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7],
                   nom, gains[0], gains[1], gains[2], o_ref)  # fmt: skip

    @inline
    def axpy(y, k, h):
        return (y[0] + h * k[0], y[1] + h * k[1], y[2] + h * k[2], y[3] + h * k[3], y[4] + h * k[4])

    @numba.njit(parallel=True)
    def kernel(P, x0, dt, steps, nominal, gains, o_ref, out):
        nom = (nominal[0], nominal[1], nominal[2], nominal[3], nominal[4], nominal[5], nominal[6])
        g = (gains[0], gains[1], gains[2])
        for i in numba.prange(P.shape[0]):
            p = (P[i, 0], P[i, 1], P[i, 2], P[i, 3], P[i, 4], P[i, 5], P[i, 6], P[i, 7])
            y = (x0[0], x0[1], x0[2], x0[3], x0[4])
            for _ in range(steps):
                k1 = f(y, p, nom, g, o_ref)
                k2 = f(axpy(y, k1, 0.5 * dt), p, nom, g, o_ref)
                k3 = f(axpy(y, k2, 0.5 * dt), p, nom, g, o_ref)
                k4 = f(axpy(y, k3, dt), p, nom, g, o_ref)
                y = (
                    y[0] + dt / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
                    y[1] + dt / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
                    y[2] + dt / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
                    y[3] + dt / 6.0 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
                    y[4] + dt / 6.0 * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
                )
            for j in range(5):
                out[i, j] = y[j]

    return kernel
