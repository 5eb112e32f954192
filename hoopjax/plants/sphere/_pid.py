r"""Feedback regularization plus geometric PID for the sphere (docs/sphere.md, "The controller").

The paper's Section II (Madhushani, Maithripala and Berg) for the interconnected system whose
output system is the shell and whose actuator system is the pendulum. Eliminating the
pendulum's acceleration from :mod:`.dynamics`' ``M (omega_s', omega_a') = f`` gives the shell's
equation

.. math:: K\,\dot\omega_s = h - B\,\tau,\qquad
          K = M_{ss} - M_{sa}M_{aa}^{-1}M_{as},\quad B = \mathbb 1 + M_{sa}M_{aa}^{-1},\quad
          h = f_s^0 - M_{sa}M_{aa}^{-1} f_a^0,

with ``f^0`` the forces of :func:`.dynamics.generalized_forces` at ``tau = 0``. ``K`` (the
shell's inertia with the pendulum's reaction) and ``B`` depend only on the pendulum's attitude and
``h`` only on it, its rate and gravity. The covariant derivative of the shell's velocity in the
metric ``K`` is :math:`K\nabla\omega := K\dot\omega + \tfrac12\dot K\omega` (so that
:math:`\tfrac{d}{dt}\tfrac12\omega^TK\omega = \omega^T K\nabla\omega`), the hoop's eq.
(LeviCivitaS) in three dimensions.

With the error ``e = p - p_ref``, the rolling reference ``omega_ref = (-p_ref_dot_2,
p_ref_dot_1, 0) / r``, ``omega_e = omega_s - omega_ref`` and the error's pullback
``eta = (-e_2, e_1, 0)`` (so that ``r (eta_2, -eta_1) = r e``), the controller's nominal model
(the level plane, ``beta = 0``) sets

.. math:: \hat B\tau = \hat h + \tfrac12\dot{\hat K}\omega_e - \tilde\tau,\qquad
          \tilde\tau = -\hat K\,(k_p\eta + k_d\omega_e + k_I v_I),\qquad
          \dot v_I = \eta - \tfrac12\hat K^{-1}\dot{\hat K} v_I,

eqs. (GeneralPID) and (GeneralI), so that for a plant equal to the model
:math:`K\nabla\omega_e = \Delta + \tilde\tau` with ``Delta = h - h_hat - K omega_ref'``, the
incline and the reference's acceleration, which the integral removes when they are constant.
In the rolling directions this is, linearized, the hoop's loop ``s^3 + k_d s^2 + r k_p s + r
k_I`` on each axis of the plane; in the third direction (``e3``: the shell's spin, which does not
move its centre) ``eta`` and ``v_I`` are zero and the law damps the spin with ``k_d``. Confined
to the e1-e3 plane it is the hoop's law (tested).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from hoopjax._pytree import pytree_dataclass
from hoopjax.core import AbstractController, Gains, validate_gains
from hoopjax.plants.sphere import dynamics
from hoopjax.plants.sphere._params import SphereParams
from hoopjax.plants.sphere._plant import Sphere
from hoopjax.plants.sphere.dynamics import SphereState


class SpherePIDState(NamedTuple):
    """The controller's own state: the integral ``v_I`` of eq. (GeneralI) (rad, a shell velocity:
    ``r (v_I2, -v_I1)`` is the integral of the position error, m s)."""

    v_int: jnp.ndarray


def shell_equation(p: SphereParams, q_a, omega_a, beta=0.0, psi=0.0):
    """``(K, B, h)`` of the shell's equation ``K omega_s' = h - B tau`` (module docstring)."""
    M = dynamics.mass_matrix(p, q_a)
    zero = jnp.zeros(3, M.dtype)
    x = SphereState(p=zero[:2], q_s=jnp.zeros(4, M.dtype), q_a=q_a, omega_s=zero, omega_a=omega_a)
    f = dynamics.generalized_forces(p, x, zero, beta, psi)
    M_ss, M_sa, M_as, M_aa = M[:3, :3], M[:3, 3:], M[3:, :3], M[3:, 3:]
    coupling = jnp.linalg.solve(M_aa.T, M_sa.T).T  # M_sa M_aa^-1
    K = M_ss - coupling @ M_as
    B = jnp.eye(3, dtype=M.dtype) + coupling
    h = f[:3] - coupling @ f[3:]
    return K, B, h


def shell_inertia_rate(p: SphereParams, q_a, omega_a):
    """``(K, dK/dt)`` along the pendulum's motion (forward-mode autodiff of ``K(q_a)``)."""

    def inertia(q):
        return shell_equation(p, q, omega_a)[0]

    return jax.jvp(inertia, (q_a,), (dynamics.quaternion_rate(q_a, omega_a),))


def rolling_velocity(r, p_dot):
    """The shell's angular velocity that rolls its centre at ``p_dot`` without spin (rad/s)."""
    return jnp.stack([-p_dot[1], p_dot[0], jnp.zeros_like(p_dot[0])]) / r


def pullback(e):
    """``eta = (-e_2, e_1, 0)``: the position error as a shell velocity (``r (eta_2, -eta_1) = r e``)."""
    return jnp.stack([-e[1], e[0], jnp.zeros_like(e[0])])


@pytree_dataclass
class SpherePID(AbstractController):
    """Regularized geometric PID for the sphere: gains (:class:`hoopjax.core.Gains`, the
    hoop's units and loop per axis) and the controller's nominal model.

    Implements :class:`hoopjax.core.AbstractController` with state :class:`SpherePIDState`.
    """

    gains: Gains = Gains()
    nominal: SphereParams = SphereParams()

    def init(self, x0) -> SpherePIDState:
        """The integral at t = 0: zero."""
        return SpherePIDState(v_int=jnp.zeros(3, jnp.result_type(x0.omega_s)))

    def integral(self, state: SpherePIDState):
        return state.v_int

    def evaluate(self, state: SpherePIDState, y, ref):
        """Motor torque (N m, plane frame, on the pendulum) and ``dv_I/dt`` from the measured state
        ``y`` and ``ref = (p_ref, p_ref_dot, p_ref_ddot)``."""
        p, k = self.nominal, self.gains
        K, B, h = shell_equation(p, y.q_a, y.omega_a)
        _, K_dot = shell_inertia_rate(p, y.q_a, y.omega_a)
        eta = pullback(y.p - ref[0])
        omega_e = y.omega_s - rolling_velocity(p.r, ref[1])
        v_int = state.v_int
        pid = -K @ (k.kp * eta + k.kd * omega_e + k.ki * v_int)
        tau = jnp.linalg.solve(B, h + 0.5 * K_dot @ omega_e - pid)
        v_int_dot = eta - 0.5 * jnp.linalg.solve(K, K_dot @ v_int)
        return tau, SpherePIDState(v_int=v_int_dot)

    def validate(self, name: str = "controller") -> None:
        del name
        Sphere(params=self.nominal).validate("controller nominal plant")
        validate_gains(self.gains)
