r"""Linear state feedback with integral action (LQI), designed by LQR on the nominal model.

A second controller through the same interface as the geometric PID, as a
linear baseline for sweeps. The nominal model is linearized about the
level-ground equilibrium (``beta = 0``, actuator hanging, at rest); the
controller does not know the incline either, and its integral state rejects
it. With ``z = (o_e, omega_e, theta_a, omega_a, xi)``, ``xi_dot = o_e``:

.. math::

    \dot z = A z + B \tau,\quad
    A = \begin{bmatrix} 0 & -r & 0 & 0 & 0\\ 0 & 0 & a_\omega & 0 & 0\\
        0 & 0 & 0 & 1 & 0\\ 0 & 0 & a_a & 0 & 0\\ 1 & 0 & 0 & 0 & 0\end{bmatrix},\quad
    B = (0, b_\omega, 0, b_a, 0)^T

with ``a = d(omega_dot, omega_a_dot)/d theta_a`` and ``b = d(...)/d tau`` from
autodiff of :func:`hoopjax.model.dynamics.accelerations`, and

.. math:: \tau = -K z, \qquad K = R^{-1} B^T P, \qquad A^T P + P A - P B R^{-1} B^T P + Q = 0,

the continuous algebraic Riccati equation, solved by the stable invariant
subspace of the Hamiltonian matrix (checked against scipy in the tests).
The default weights (``Q = diag(1/0.8^2, 1, 1/0.5^2, 1/20^2, 1)``,
``R = 1/10^2``: 80 cm of error, 1 rad/s, half a radian, 20 rad/s and 1 m s of
integral cost as much as 10 N m of torque) were chosen for a closed loop of
about the geometric PID's speed on the paper's scenario (docs/realism.md).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hoopjax._pytree import is_concrete, pytree_dataclass
from hoopjax._validate import require_positive
from hoopjax.core import AbstractController, solve_care
from hoopjax.plants.hoop import dynamics
from hoopjax.plants.hoop._params import PlantParams, pendulum, validate_plant

DEFAULT_Q = (1 / 0.8**2, 1.0, 1 / 0.5**2, 1 / 20.0**2, 1.0)
DEFAULT_R = 1 / 10.0**2


class LQIState(NamedTuple):
    """The integral of the position error, xi (m s)."""

    xi: jnp.ndarray


@pytree_dataclass
class LQI(AbstractController):
    """``tau = -K (o_e, omega_e, theta_a, omega_a, xi)``; build with :func:`lqi`.

    ``K`` (a length-5 array, a pytree leaf) and ``r`` (the nominal hoop radius,
    for ``omega_ref = -o_ref_dot / r``).
    """

    law = "lqi"
    K: jnp.ndarray
    r: float = 0.18

    def init(self, x0) -> LQIState:
        """Integral state at t = 0 (``x0.o_int`` of the initial :class:`State`)."""
        return LQIState(xi=x0.o_int)

    def integral(self, state: LQIState):
        """The integral state xi, reported as ``State.o_int``."""
        return state.xi

    def validate(self, name: str = "LQI") -> None:
        if not is_concrete(self):
            return
        K = np.asarray(self.K, dtype=float)
        if K.shape[-1:] != (5,) or not np.all(np.isfinite(K)):
            raise ValueError(f"{name}: K must be 5 finite gains, got shape {K.shape}")
        require_positive(f"{name}: r", self.r)

    def evaluate(self, state: LQIState, y, ref):
        o_e = y.o - ref[0]
        omega_e = y.omega + ref[1] / self.r
        K = self.K
        tau = -(K[0] * o_e + K[1] * omega_e + K[2] * y.theta_a + K[3] * y.omega_a + K[4] * state.xi)
        return tau, LQIState(xi=o_e)


def linearization(nominal: PlantParams):
    """(A, B) of the augmented error model above, as float64 numpy arrays."""
    with jax.enable_x64(True):
        p = jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float64), nominal)
        zero = jnp.float64(0.0)
        jac = jax.jacfwd(
            lambda th, tau: jnp.stack(dynamics.accelerations(p, zero, th, zero, tau)), argnums=(0, 1)
        )
        (a_omega, a_a), (b_omega, b_a) = (np.asarray(j) for j in jac(zero, zero))
        r = float(p.r)
    A = np.zeros((5, 5))
    A[0, 1], A[1, 2], A[2, 3], A[3, 2], A[4, 0] = -r, a_omega, 1.0, a_a, 1.0
    B = np.array([0.0, b_omega, 0.0, b_a, 0.0])[:, None]
    return A, B


#: Newton-Kleinman iterations of :func:`lqr_gain`: quadratic convergence from the default
#: design reaches float64 round-off within 8 for weights within e^+-3 of the default (tested).
NEWTON_ITERATIONS = 12


def lqr_gain(A, B, Q, R, K0, iterations: int = NEWTON_ITERATIONS):
    r"""The LQR gain ``K = R^{-1} B^T P`` by Newton-Kleinman iteration, traceable and
    differentiable in ``Q`` (the diagonal, 5 weights) and ``R`` (a scalar).

    From a stabilizing ``K0`` (any weights' design: every iterate then stays stabilizing,
    Kleinman 1968), each step solves the Lyapunov equation
    :math:`(A - B K)^T P + P (A - B K) + Q + K^T R K = 0` (a 25 x 25 linear system in the
    entries of P) and sets :math:`K = R^{-1} B^T P`. ``A``, ``B``, ``K0``: the concrete
    design's arrays (:func:`linearization`, :func:`lqi`).
    """
    A, B = jnp.asarray(A), jnp.asarray(B)
    dtype = jnp.result_type(Q)
    A, B = A.astype(dtype), B.astype(dtype)
    n = A.shape[0]
    Qm = jnp.diag(jnp.asarray(Q, dtype))
    eye = jnp.eye(n, dtype=dtype)
    R = jnp.asarray(R, dtype)

    def newton(_, K):
        closed = A - B @ K
        lyapunov = jnp.kron(closed.T, eye) + jnp.kron(eye, closed.T)
        rhs = -(Qm + R * K.T @ K)
        P = _gauss_jordan_solve(lyapunov, rhs.reshape(-1)).reshape(n, n)
        P = 0.5 * (P + P.T)
        return (B.T @ P) / R

    return jax.lax.fori_loop(0, iterations, newton, jnp.asarray(K0, dtype).reshape(1, n)).reshape(n)


def _gauss_jordan_solve(M, b):
    """``M^{-1} b`` by Gauss-Jordan elimination with partial pivoting, in plain array operations.

    LAPACK's solver is a custom call; inside a program sharded over several CPU devices (a
    tuning step) it deadlocked XLA's thread pool on a 2-core machine, which plain operations
    do not. For the 25 x 25 Lyapunov system: 25 small steps.
    """
    n = M.shape[0]
    rows = jnp.arange(n)
    A = jnp.concatenate([M, b[:, None]], axis=1)
    for j in range(n):  # unrolled (static indices): a fori_loop here gave wrong derivatives
        pivot = jnp.argmax(jnp.where(rows >= j, jnp.abs(A[:, j]), -1.0))
        A = A[jnp.where(rows == j, pivot, jnp.where(rows == pivot, j, rows))]
        A = A.at[j].set(A[j] / A[j, j])
        A = A - jnp.outer(jnp.where(rows == j, 0.0, A[:, j]), A[j])
    return A[:, n]


def lqi(nominal: PlantParams | None = None, Q=DEFAULT_Q, R=DEFAULT_R) -> LQI:
    """Design the LQI controller for ``nominal`` (default: the paper's robot).

    ``Q``: five non-negative weights on (o_e, omega_e, theta_a, omega_a, xi);
    ``R``: positive weight on the torque (N m)^-2.
    """
    nominal = nominal or pendulum()
    validate_plant(nominal, name="LQI nominal plant", warn=False)
    Q = np.asarray(Q, dtype=float)
    if Q.shape != (5,) or not np.all(np.isfinite(Q)) or np.any(Q < 0):
        raise ValueError(f"LQI: Q must be 5 finite non-negative weights, got {Q.tolist()}")
    if not np.isfinite(R) or R <= 0:
        raise ValueError(f"LQI: R must be positive and finite, got {R!r}")
    A, B = linearization(nominal)
    P = solve_care(A, B, np.diag(Q), np.array([[R]]))
    K = (B.T @ P / R).ravel()
    return LQI(K=K, r=float(nominal.r))
