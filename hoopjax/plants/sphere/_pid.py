r"""Feedback regularization plus geometric PID for the sphere (docs/sphere.md, "The controller").

The paper's Section II (Madhushani, Maithripala and Berg) for the interconnected system whose
output system is the shell and whose actuator system is the pendulum, on the shell's equation
``K omega_s' = h - B tau`` (:mod:`._shell`). The covariant derivative of the shell's velocity in
the metric ``K`` is :math:`K\nabla\omega := K\dot\omega + \tfrac12\dot K\omega` (so that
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

import jax.numpy as jnp

from hoopjax._pytree import pytree_dataclass
from hoopjax.core import AbstractController, Gains, validate_gains
from hoopjax.plants.sphere._linalg import solve3
from hoopjax.plants.sphere._params import SphereParams
from hoopjax.plants.sphere._plant import Sphere
from hoopjax.plants.sphere._shell import pullback, rolling_velocity, shell_equation_rate


class SpherePIDState(NamedTuple):
    """The controller's own state: the integral ``v_I`` of eq. (GeneralI), in the shell velocity's
    directions (m s: ``(v_I2, -v_I1)`` is the integral of the position error)."""

    v_int: jnp.ndarray


@pytree_dataclass
class SpherePID(AbstractController):
    """Regularized geometric PID for the sphere: gains (:class:`hoopjax.core.Gains`, the
    hoop's units and loop per axis) and the controller's nominal model.

    Implements :class:`hoopjax.core.AbstractController` with state :class:`SpherePIDState`.
    """

    law = "pid"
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
        K, B, h, K_dot = shell_equation_rate(p, y.q_a, y.omega_a)
        eta = pullback(y.p - ref[0])
        omega_e = y.omega_s - rolling_velocity(p.r, ref[1])
        v_int = state.v_int
        pid = -K @ (k.kp * eta + k.kd * omega_e + k.ki * v_int)
        tau = solve3(B, h + 0.5 * K_dot @ omega_e - pid)
        v_int_dot = eta - 0.5 * solve3(K, K_dot @ v_int)
        return tau, SpherePIDState(v_int=v_int_dot)

    def validate(self, name: str = "controller") -> None:
        del name
        Sphere(params=self.nominal).validate("controller nominal plant")
        validate_gains(self.gains)
