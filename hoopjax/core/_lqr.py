"""Linear-quadratic regulator design shared by every plant's LQI."""

from __future__ import annotations

import numpy as np


def solve_care(A, B, Q, R) -> np.ndarray:
    """P of the continuous algebraic Riccati equation (Hamiltonian eigenvector method)."""
    n = A.shape[0]
    R_inv = np.linalg.inv(np.atleast_2d(R))
    H = np.block([[A, -B @ R_inv @ B.T], [-Q, -A.T]])
    values, vectors = np.linalg.eig(H)
    stable = vectors[:, values.real < 0]
    if stable.shape[1] != n:
        raise ValueError("LQR design failed: the linearized model is not stabilizable with these weights")
    P = np.real(stable[n:] @ np.linalg.inv(stable[:n]))
    return 0.5 * (P + P.T)
