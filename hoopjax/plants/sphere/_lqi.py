r"""The sphere's LQI: linear state feedback with integral action, designed by LQR on the nominal
model linearized about the hanging equilibrium on level ground (docs/sphere.md).

The error state is

.. math:: z = (e_1, e_2,\ \varphi_1, \varphi_2,\ \omega_{e1}, \omega_{e2}, \omega_{e3},\
          \omega_{a1}, \omega_{a2},\ \xi_1, \xi_2),\qquad \dot\xi = e,

with ``e = p - p_ref``, ``omega_e = omega_s - omega_ref`` (the rolling reference of the PID),
``phi`` the pendulum's tilt from hanging (:func:`tilt`: a horizontal rotation vector, blind to the
pendulum's yaw; ``q_a ~ (1, phi/2)`` near hanging) and its rate ``omega_a``. ``A`` and ``B`` come
from ``jax.jacfwd`` of :func:`.dynamics.accelerations` at rest with both attitudes the identity,
``beta = 0``. The pendulum's rotation and rate about ``e3`` are left out: with them the total spin
``I_s omega_s3 + J_3 omega_a3`` is a conserved, uncontrollable mode at 0 and no LQR exists; the
law damps the shell's spin through ``omega_e3`` (as the PID does) and leaves the pendulum's yaw
to the zero dynamics. ``tau = -K z`` (``K``: 3 x 11) with ``K = R^{-1} B^T P`` from the Riccati
equation (:func:`hoopjax.core.solve_care`). In the e1-e3 plane the design is the hoop's
LQI (tested).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hoopjax._pytree import is_concrete, pytree_dataclass
from hoopjax._small_arrays import dot
from hoopjax._validate import require_positive
from hoopjax.core import AbstractController, solve_care
from hoopjax.plants.sphere import dynamics
from hoopjax.plants.sphere._params import SphereParams
from hoopjax.plants.sphere._plant import Sphere
from hoopjax.plants.sphere._shell import rolling_velocity

#: The weights on z: per axis 80 cm of error, half a radian of tilt, 1 rad/s of rolling rate, 20 rad/s
#: of pendulum rate and 1 m s of integral cost as much as 10 N m on a motor (``DEFAULT_R``), the
#: hoop's LQI weights (in the plane the two designs are equal: tested); the shell's spin (decoupled
#: at hanging) as much at 68 rad/s, which puts its pole at 7 rad/s, where the PID's k_d puts it
#: (weighted as a rolling rate, its pole was at 476 rad/s: unstable under any control below 240 Hz).
DEFAULT_Q = (
    (1 / 0.8**2,) * 2 + (1 / 0.5**2,) * 2 + (1.0,) * 2 + (1 / 68.0**2,) + (1 / 20.0**2,) * 2 + (1.0,) * 2
)
DEFAULT_R = 1 / 10.0**2
#: The rows of the linearized state (p, phi, omega_s, omega_a) that z keeps: e, phi_12,
#: omega_s, omega_a12 (the pendulum's yaw and its rate left out).
_KEPT = (0, 1, 2, 3, 5, 6, 7, 8, 9)
STATE_SIZE = 11


class SphereLQIState(NamedTuple):
    """The integral of the position error, xi (m s, 2)."""

    xi: jnp.ndarray


@pytree_dataclass
class SphereLQI(AbstractController):
    """``tau = -K z`` (module docstring); build with :func:`lqi`. ``K``: 3 x 11 (a pytree leaf),
    ``r``: the nominal shell radius (for the rolling reference)."""

    law = "lqi"
    K: jnp.ndarray
    r: float = 0.18

    def init(self, x0) -> SphereLQIState:
        return SphereLQIState(xi=jnp.zeros(2, jnp.result_type(x0.p)))

    def integral(self, state: SphereLQIState):
        return state.xi

    def evaluate(self, state: SphereLQIState, y, ref):
        e = y.p - ref[0]
        omega_e = y.omega_s - rolling_velocity(self.r, ref[1])
        z = jnp.concatenate([e, tilt(y.q_a), omega_e, y.omega_a[:2], state.xi])
        return -self.K @ z, SphereLQIState(xi=e)

    def validate(self, name: str = "LQI") -> None:
        if not is_concrete(self):
            return
        K = np.asarray(self.K, dtype=float)
        if K.shape != (3, STATE_SIZE) or not np.all(np.isfinite(K)):
            raise ValueError(f"{name}: K must be 3 x {STATE_SIZE} finite gains, got shape {K.shape}")
        require_positive(f"{name}: r", self.r)


def tilt(q_a):
    """The pendulum's tilt from hanging as a horizontal rotation vector ``(phi_1, phi_2)`` (rad):
    its axis along ``e3 x b3``, its size the angle between ``b3`` and ``e3``. It does not change when
    the pendulum turns about the vertical (its yaw, which the LQI leaves free), and near hanging it is
    the first two components of the rotation vector."""
    b3 = dynamics.rotation(q_a)[:, 2]
    c = jnp.stack([-b3[1], b3[0]])  # (e3 x b3)_{1,2}
    s2 = dot(c, c)
    safe = jnp.where(s2 > 0, s2, 1.0)  # no NaN in the derivative when hanging straight
    sine = jnp.sqrt(safe)
    scale = jnp.where(s2 > 0, jnp.arctan2(sine, b3[2]) / sine, 1.0)
    return scale * c


def full_linearization(nominal: SphereParams):
    """``(A, B)`` of ``d(p, phi, omega_s, omega_a)/dt`` (11 states, 3 torques) at rest with both
    attitudes the identity on level ground, by ``jax.jacfwd`` of :func:`.dynamics.accelerations`
    (float64 numpy arrays)."""
    with jax.enable_x64(True):
        p = jax.tree_util.tree_map(lambda v: jnp.asarray(v, jnp.float64), nominal)

        def rates(state, tau):
            position, phi, omega_s, omega_a = state[:2], state[2:5], state[5:8], state[8:11]
            q_a = jnp.concatenate([jnp.ones(1), phi / 2.0])
            q_a = q_a / jnp.linalg.norm(q_a)
            x = dynamics.SphereState(position, jnp.asarray([1.0, 0.0, 0.0, 0.0]), q_a, omega_s, omega_a)
            domega_s, domega_a = dynamics.accelerations(p, x, tau, 0.0, 0.0)
            return jnp.concatenate([dynamics.shell_velocity(p, omega_s), omega_a, domega_s, domega_a])

        jacobians = jax.jacfwd(rates, argnums=(0, 1))(jnp.zeros(11), jnp.zeros(3))
    return tuple(np.asarray(j) for j in jacobians)


def linearization(nominal: SphereParams):
    """(A, B) of the error model (11 x 11 and 11 x 3), as float64 numpy arrays: the rows and columns
    of :func:`full_linearization` that ``z`` keeps, and the integral ``xi_dot = e``."""
    A_full, B_full = full_linearization(nominal)
    kept = list(_KEPT)
    A = np.zeros((STATE_SIZE, STATE_SIZE))
    A[:9, :9] = A_full[np.ix_(kept, kept)]
    A[9:, :2] = np.eye(2)
    B = np.zeros((STATE_SIZE, 3))
    B[:9] = B_full[kept]
    return A, B


def lqi(nominal: SphereParams | None = None, Q=DEFAULT_Q, R=DEFAULT_R) -> SphereLQI:
    """Design the LQI for ``nominal`` (default: the nominal sphere). ``Q``: eleven non-negative
    weights on z; ``R``: the positive weight on each motor's torque (N m)^-2."""
    nominal = nominal or SphereParams()
    Sphere(params=nominal).validate("LQI nominal plant")
    Q = np.asarray(Q, dtype=float)
    if Q.shape != (STATE_SIZE,) or not np.all(np.isfinite(Q)) or np.any(Q < 0):
        raise ValueError(f"LQI: Q must be {STATE_SIZE} finite non-negative weights, got {Q.tolist()}")
    if not np.isfinite(R) or R <= 0:
        raise ValueError(f"LQI: R must be positive and finite, got {R!r}")
    A, B = linearization(nominal)
    P = solve_care(A, B, np.diag(Q), R * np.eye(3))
    return SphereLQI(K=B.T @ P / R, r=float(nominal.r))
