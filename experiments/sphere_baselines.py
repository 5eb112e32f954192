"""The sphere's closed loop as a numba kernel: the baseline of ``experiments/sphere_bench.py``.

The same continuous loop as hoopjax's (:class:`hoopjax.plants.sphere.SpherePID` on the nominal
model driving :class:`hoopjax.plants.sphere.Sphere`, RK4 with the controller's integral in the
state, both quaternions renormalized after every step), written out by hand in float64: the 6 x 6
mass matrix and forces of :mod:`hoopjax.plants.sphere.dynamics`, the shell equation ``K, B, h`` of
:mod:`hoopjax.plants.sphere._shell` and its rate ``dK/dt`` by the derivative of the rotation
formula along the quaternion's rate (what hoopjax's ``jax.jvp`` computes), Gaussian elimination
with partial pivoting for the solves. Work arrays are allocated once per rollout; the rollouts run
in parallel (``prange``). Needs numba (``pip install -e ".[bench]"``).

State layout (19): p (2), q_s (4), q_a (4), omega_s (3), omega_a (3), v_I (3). A rollout's
parameters (11): m_s, I_s, r, m_a, J_1, J_2, J_3, l, g, beta, psi.
"""

from __future__ import annotations

import numpy as np

try:
    import numba
except ImportError:  # optional
    numba = None

N_STATE = 19


def _make():
    jit = numba.njit  # not inline="always": numba then compiles for about 10 minutes

    @jit
    def rotation(q, R):
        w, x, y, z = q[0], q[1], q[2], q[3]
        R[0, 0] = 1 - 2 * (y * y + z * z)
        R[0, 1] = 2 * (x * y - w * z)
        R[0, 2] = 2 * (x * z + w * y)
        R[1, 0] = 2 * (x * y + w * z)
        R[1, 1] = 1 - 2 * (x * x + z * z)
        R[1, 2] = 2 * (y * z - w * x)
        R[2, 0] = 2 * (x * z - w * y)
        R[2, 1] = 2 * (y * z + w * x)
        R[2, 2] = 1 - 2 * (x * x + y * y)

    @jit
    def rotation_rate(q, dq, dR):
        w, x, y, z = q[0], q[1], q[2], q[3]
        dw, dx, dy, dz = dq[0], dq[1], dq[2], dq[3]
        dR[0, 0] = -4 * (y * dy + z * dz)
        dR[0, 1] = 2 * (dx * y + x * dy - dw * z - w * dz)
        dR[0, 2] = 2 * (dx * z + x * dz + dw * y + w * dy)
        dR[1, 0] = 2 * (dx * y + x * dy + dw * z + w * dz)
        dR[1, 1] = -4 * (x * dx + z * dz)
        dR[1, 2] = 2 * (dy * z + y * dz - dw * x - w * dx)
        dR[2, 0] = 2 * (dx * z + x * dz - dw * y - w * dy)
        dR[2, 1] = 2 * (dy * z + y * dz + dw * x + w * dx)
        dR[2, 2] = -4 * (x * dx + y * dy)

    @jit
    def quaternion_rate(q, w0, w1, w2, out, k):
        """out[k:k+4] = 1/2 (0, omega) x q."""
        qw, qx, qy, qz = q[0], q[1], q[2], q[3]
        out[k] = 0.5 * -(w0 * qx + w1 * qy + w2 * qz)
        out[k + 1] = 0.5 * (qw * w0 + (w1 * qz - w2 * qy))
        out[k + 2] = 0.5 * (qw * w1 + (w2 * qx - w0 * qz))
        out[k + 3] = 0.5 * (qw * w2 + (w0 * qy - w1 * qx))

    @jit
    def hat(v, H):
        H[0, 0] = 0.0
        H[0, 1] = -v[2]
        H[0, 2] = v[1]
        H[1, 0] = v[2]
        H[1, 1] = 0.0
        H[1, 2] = -v[0]
        H[2, 0] = -v[1]
        H[2, 1] = v[0]
        H[2, 2] = 0.0

    @jit
    def mass_and_forces(P, q_a, w, tau, beta, psi, W, M, f):
        """M (6 x 6) and f (6) of dynamics.mass_matrix and generalized_forces at q_a, omega_a = w."""
        m_s, I_s, r, m_a, l, g = P[0], P[1], P[2], P[3], P[7], P[8]
        R, Bh, J = W[0], W[1], W[2]
        rotation(q_a, R)
        b3 = (R[0, 2], R[1, 2], R[2, 2])
        Bh[0, 0], Bh[0, 1], Bh[0, 2] = 0.0, -b3[2], b3[1]
        Bh[1, 0], Bh[1, 1], Bh[1, 2] = b3[2], 0.0, -b3[0]
        Bh[2, 0], Bh[2, 1], Bh[2, 2] = -b3[1], b3[0], 0.0
        for i in range(3):
            for j in range(3):
                J[i, j] = R[i, 0] * P[4] * R[j, 0] + R[i, 1] * P[5] * R[j, 1] + R[i, 2] * P[6] * R[j, 2]
        m = m_s + m_a
        c = m_a * r * l
        for i in range(6):
            for j in range(6):
                M[i, j] = 0.0
        M[0, 0] = I_s + m * r * r
        M[1, 1] = I_s + m * r * r
        M[2, 2] = I_s
        # E = hat(e3) = [[0, -1, 0], [1, 0, 0], [0, 0, 0]]: (E B)_ij = -B_1j (i = 0), B_0j (i = 1)
        for j in range(3):
            M[0, 3 + j] = -c * Bh[1, j]
            M[1, 3 + j] = c * Bh[0, j]
            # (B E)_ij = B_i1 (j = 0), -B_i0 (j = 1), 0 (j = 2)
            M[3 + j, 0] = c * Bh[j, 1]
            M[3 + j, 1] = -c * Bh[j, 0]
        for i in range(3):
            for j in range(3):
                bb = Bh[i, 0] * Bh[0, j] + Bh[i, 1] * Bh[1, j] + Bh[i, 2] * Bh[2, j]
                M[3 + i, 3 + j] = J[i, j] - m_a * l * l * bb
        s = np.sin(beta)
        gv = (-g * s * np.cos(psi), -g * s * np.sin(psi), -g * np.cos(beta))
        wb = w[0] * b3[0] + w[1] * b3[1] + w[2] * b3[2]
        ww = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
        cen = (w[0] * wb - b3[0] * ww, w[1] * wb - b3[1] * ww, w[2] * wb - b3[2] * ww)  # w x (w x b3)
        v = (m * gv[0] + m_a * l * cen[0], m * gv[1] + m_a * l * cen[1], m * gv[2] + m_a * l * cen[2])
        # r e3 x v = r (-v1, v0, 0)
        f[0] = -tau[0] - r * v[1]
        f[1] = -tau[1] + r * v[0]
        f[2] = -tau[2]
        Jw = (
            J[0, 0] * w[0] + J[0, 1] * w[1] + J[0, 2] * w[2],
            J[1, 0] * w[0] + J[1, 1] * w[1] + J[1, 2] * w[2],
            J[2, 0] * w[0] + J[2, 1] * w[1] + J[2, 2] * w[2],
        )
        bg = (b3[1] * gv[2] - b3[2] * gv[1], b3[2] * gv[0] - b3[0] * gv[2], b3[0] * gv[1] - b3[1] * gv[0])
        bw = (b3[1] * w[2] - b3[2] * w[1], b3[2] * w[0] - b3[0] * w[2], b3[0] * w[1] - b3[1] * w[0])
        wJw = (w[1] * Jw[2] - w[2] * Jw[1], w[2] * Jw[0] - w[0] * Jw[2], w[0] * Jw[1] - w[1] * Jw[0])
        for i in range(3):
            f[3 + i] = tau[i] - wJw[i] - m_a * l * bg[i] - m_a * l * l * bw[i] * wb

    @jit
    def solve(A, b, n, x, T):
        """x = A^-1 b for the leading n x n block, by Gaussian elimination with partial pivoting
        on the work copy T (n x (n + 1))."""
        for i in range(n):
            for j in range(n):
                T[i, j] = A[i, j]
            T[i, n] = b[i]
        for k in range(n):
            p = k
            for i in range(k + 1, n):
                if abs(T[i, k]) > abs(T[p, k]):
                    p = i
            if p != k:
                for j in range(n + 1):
                    T[k, j], T[p, j] = T[p, j], T[k, j]
            for i in range(k + 1, n):
                factor = T[i, k] / T[k, k]
                for j in range(k, n + 1):
                    T[i, j] -= factor * T[k, j]
        for i in range(n - 1, -1, -1):
            s = T[i, n]
            for j in range(i + 1, n):
                s -= T[i, j] * x[j]
            x[i] = s / T[i, i]

    @jit
    def inverse3(A, out):
        a, b, c = A[0, 0], A[0, 1], A[0, 2]
        d, e, f = A[1, 0], A[1, 1], A[1, 2]
        g, h, i = A[2, 0], A[2, 1], A[2, 2]
        det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
        out[0, 0] = (e * i - f * h) / det
        out[0, 1] = (c * h - b * i) / det
        out[0, 2] = (b * f - c * e) / det
        out[1, 0] = (f * g - d * i) / det
        out[1, 1] = (a * i - c * g) / det
        out[1, 2] = (c * d - a * f) / det
        out[2, 0] = (d * h - e * g) / det
        out[2, 1] = (b * g - a * h) / det
        out[2, 2] = (a * e - b * d) / det

    @jit
    def matmul3(A, B, out):
        for i in range(3):
            for j in range(3):
                out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]

    @jit
    def controller(N, gains, y, tau, dv, W, M, f, dq, T, v6):
        """The PID's torque ``tau`` and ``dv_I/dt`` at state ``y`` (model N, level plane, p_ref = 0)."""
        kp, kd, ki = gains[0], gains[1], gains[2]
        q_a = y[6:10]
        w = y[13:16]
        zero = v6[3:6]
        zero[0] = zero[1] = zero[2] = 0.0
        mass_and_forces(N, q_a, w, zero, 0.0, 0.0, W, M, f)
        R, Bh = W[0], W[1]
        dR, dJ, dBh, A, C, dA, K, dK, X, Y = W[3], W[4], W[5], W[6], W[7], W[8], W[9], W[10], W[11], W[12]
        # The blocks: M_ss (0:3, 0:3), M_sa (0:3, 3:6), M_as (3:6, 0:3), M_aa (3:6, 3:6).
        for i in range(3):
            for j in range(3):
                X[i, j] = M[3 + i, 3 + j]
        inverse3(X, A)  # M_aa^-1
        for i in range(3):
            for j in range(3):
                C[i, j] = M[i, 3] * A[0, j] + M[i, 4] * A[1, j] + M[i, 5] * A[2, j]  # M_sa M_aa^-1
        for i in range(3):
            for j in range(3):
                K[i, j] = M[i, j] - (C[i, 0] * M[3, j] + C[i, 1] * M[4, j] + C[i, 2] * M[5, j])
        h = (
            f[0] - (C[0, 0] * f[3] + C[0, 1] * f[4] + C[0, 2] * f[5]),
            f[1] - (C[1, 0] * f[3] + C[1, 1] * f[4] + C[1, 2] * f[5]),
            f[2] - (C[2, 0] * f[3] + C[2, 1] * f[4] + C[2, 2] * f[5]),
        )
        # dK/dt along q_a' = 1/2 (0, w) x q_a.
        quaternion_rate(q_a, w[0], w[1], w[2], dq, 0)
        rotation_rate(q_a, dq, dR)
        db3 = (dR[0, 2], dR[1, 2], dR[2, 2])
        dBh[0, 0], dBh[0, 1], dBh[0, 2] = 0.0, -db3[2], db3[1]
        dBh[1, 0], dBh[1, 1], dBh[1, 2] = db3[2], 0.0, -db3[0]
        dBh[2, 0], dBh[2, 1], dBh[2, 2] = -db3[1], db3[0], 0.0
        for i in range(3):
            for j in range(3):
                dJ[i, j] = (
                    dR[i, 0] * N[4] * R[j, 0] + dR[i, 1] * N[5] * R[j, 1] + dR[i, 2] * N[6] * R[j, 2]
                    + R[i, 0] * N[4] * dR[j, 0] + R[i, 1] * N[5] * dR[j, 1] + R[i, 2] * N[6] * dR[j, 2]
                )  # fmt: skip
        c = N[3] * N[2] * N[7]
        ml2 = N[3] * N[7] * N[7]
        # dM_aa = dJ - m_a l^2 (dB B + B dB); dM_sa = c E dB; dM_as = c dB E.
        for i in range(3):
            for j in range(3):
                X[i, j] = dJ[i, j] - ml2 * (
                    dBh[i, 0] * Bh[0, j] + dBh[i, 1] * Bh[1, j] + dBh[i, 2] * Bh[2, j]
                    + Bh[i, 0] * dBh[0, j] + Bh[i, 1] * dBh[1, j] + Bh[i, 2] * dBh[2, j]
                )  # fmt: skip
        matmul3(A, X, Y)
        matmul3(Y, A, dA)  # A dM_aa A; dA = -that
        for i in range(3):
            for j in range(3):
                dA[i, j] = -dA[i, j]
        # dK = -(dM_sa A M_as + M_sa dA M_as + M_sa A dM_as)
        for i in range(3):
            for j in range(3):
                dK[i, j] = 0.0
        for i in range(3):
            dsa = (-c * dBh[1, 0], -c * dBh[1, 1], -c * dBh[1, 2]) if i == 0 else (
                (c * dBh[0, 0], c * dBh[0, 1], c * dBh[0, 2]) if i == 1 else (0.0, 0.0, 0.0)
            )  # fmt: skip
            for j in range(3):
                das = (c * dBh[0, 1], c * dBh[1, 1], c * dBh[2, 1]) if j == 0 else (
                    (-c * dBh[0, 0], -c * dBh[1, 0], -c * dBh[2, 0]) if j == 1 else (0.0, 0.0, 0.0)
                )  # fmt: skip
                s = 0.0
                for a in range(3):
                    for b in range(3):
                        s += dsa[a] * A[a, b] * M[3 + b, j] + M[i, 3 + a] * dA[a, b] * M[3 + b, j]
                        s += M[i, 3 + a] * A[a, b] * das[b]
                dK[i, j] = -s
        eta = (-y[1], y[0], 0.0)
        we = (y[10], y[11], y[12])
        vi = (y[16], y[17], y[18])
        rhs = v6[0:3]
        for i in range(3):
            pid = 0.0
            for j in range(3):
                pid -= K[i, j] * (kp * eta[j] + kd * we[j] + ki * vi[j])
            rhs[i] = h[i] + 0.5 * (dK[i, 0] * we[0] + dK[i, 1] * we[1] + dK[i, 2] * we[2]) - pid
        for i in range(3):
            for j in range(3):
                X[i, j] = (1.0 if i == j else 0.0) + C[i, j]  # B = 1 + M_sa M_aa^-1
        solve(X, rhs, 3, tau, T)
        for i in range(3):
            rhs[i] = dK[i, 0] * vi[0] + dK[i, 1] * vi[1] + dK[i, 2] * vi[2]
        solve(K, rhs, 3, dv, T)
        for i in range(3):
            dv[i] = eta[i] - 0.5 * dv[i]

    @jit
    def field(P, N, gains, y, out, W, M, f, dq, T, v6, tau, dv, acc):
        controller(N, gains, y, tau, dv, W, M, f, dq, T, v6)
        mass_and_forces(P, y[6:10], y[13:16], tau, P[9], P[10], W, M, f)
        solve(M, f, 6, acc, T)
        r = P[2]
        out[0] = r * y[11]
        out[1] = -r * y[10]
        quaternion_rate(y[2:6], y[10], y[11], y[12], out, 2)
        quaternion_rate(y[6:10], y[13], y[14], y[15], out, 6)
        for i in range(6):
            out[10 + i] = acc[i]
        for i in range(3):
            out[16 + i] = dv[i]

    @numba.njit(parallel=True)
    def kernel(params, nominal, gains, x0, dt, steps, out):
        """RK4 of the closed loop for each row of ``params`` from ``x0`` (19), final states to ``out``."""
        for n in numba.prange(params.shape[0]):
            P = params[n]
            W = np.empty((13, 3, 3))
            M = np.empty((6, 6))
            f = np.empty(6)
            dq = np.empty(4)
            T = np.empty((6, 7))
            v6 = np.empty(6)
            tau = np.empty(3)
            dv = np.empty(3)
            acc = np.empty(6)
            y = x0.copy()
            s = np.empty(N_STATE)
            k1, k2, k3, k4 = np.empty(N_STATE), np.empty(N_STATE), np.empty(N_STATE), np.empty(N_STATE)
            for _ in range(steps):
                field(P, nominal, gains, y, k1, W, M, f, dq, T, v6, tau, dv, acc)
                for i in range(N_STATE):
                    s[i] = y[i] + 0.5 * dt * k1[i]
                field(P, nominal, gains, s, k2, W, M, f, dq, T, v6, tau, dv, acc)
                for i in range(N_STATE):
                    s[i] = y[i] + 0.5 * dt * k2[i]
                field(P, nominal, gains, s, k3, W, M, f, dq, T, v6, tau, dv, acc)
                for i in range(N_STATE):
                    s[i] = y[i] + dt * k3[i]
                field(P, nominal, gains, s, k4, W, M, f, dq, T, v6, tau, dv, acc)
                for i in range(N_STATE):
                    y[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                for a in (2, 6):  # the retraction: both quaternions back to unit length
                    norm = np.sqrt(y[a] ** 2 + y[a + 1] ** 2 + y[a + 2] ** 2 + y[a + 3] ** 2)
                    for i in range(4):
                        y[a + i] /= norm
            for i in range(N_STATE):
                out[n, i] = y[i]

    return kernel


def make_numba_kernel():
    """The compiled kernel ``kernel(params (n, 11), nominal (9), gains (3), x0 (19), dt, steps,
    out (n, 19))``, or None without numba."""
    return None if numba is None else _make()
