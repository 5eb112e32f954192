r"""Feedback regularization plus geometric PID (paper, Section IV).

The controller knows only its own nominal plant parameters ``p`` (never the
incline ``beta``). With ``o_e = o - o_ref``, ``omega_ref = -o_ref_dot / r``,
``omega_e = omega - omega_ref`` and ``eta_e = -o_e``:

Integral state, eq. (IntegratorError), ``I nabla_{omega_a} o_I = I eta_e``:

.. math:: \dot o_I = \eta_e - \Gamma(\theta_a)\,\omega_a\,o_I,
          \qquad \Gamma = \mathbb{I}'/(2\mathbb{I})

PID, eq. (PIDcontroller):

.. math:: \tilde\tau_u = -\mathbb{I}(\theta_a)\,(k_p\eta_e + k_d\omega_e + k_I o_I)

Regularizing plus potential-shaping control, eq. (TransformingControl) with
its ``omega_a^2`` sign corrected (docs/model.md, item P3):

.. math:: \tau_u = -\tfrac12\mathbb{I}'\omega_a\omega_e + m_a r l \sin\theta_a\,\omega_a^2
          - \tau_g^\omega(\theta_a, 0) + \tilde\tau_u

so that, for a plant equal to the nominal one, the error dynamics are exactly
``I nabla_{omega_a} omega_e = Delta_h + tilde_tau_u`` (eq. IntrinsicOmegaeDy)
with ``Delta_h = tau_g^omega(theta_a, beta) - tau_g^omega(theta_a, 0) - I omega_ref_dot``.
Here ``-tau_g^omega(theta_a, 0) = (m_a r l)^2 g sin(2 theta_a) / (2 r J)``
is the paper's third (potential-shaping) term. The motor torque is
``tau = tau_u / input_map(p, theta_a)``.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from hoopjax._pytree import pytree_dataclass
from hoopjax.core import AbstractController, Gains, trig, validate_gains
from hoopjax.plants.hoop import dynamics
from hoopjax.plants.hoop._params import PlantParams, pendulum, validate_plant


class PIDState(NamedTuple):
    """The controller's own state: the integral o_I of eq. (IntegratorError)."""

    o_int: jnp.ndarray


@pytree_dataclass
class GeometricPID(AbstractController):
    """Regularized geometric PID: gains plus the controller's nominal plant model.

    Implements :class:`hoopjax.core.AbstractController`:
    ``init(x0) -> PIDState`` and ``evaluate(state, y, ref) -> (tau, state_dot)``.
    """

    law = "pid"
    gains: Gains = Gains()
    nominal: PlantParams = pendulum()

    def init(self, x0) -> PIDState:
        """The integral state at t = 0: ``x0.o_int`` of the initial :class:`State`."""
        return PIDState(o_int=x0.o_int)

    def integral(self, state: PIDState):
        """The integral state, reported as ``State.o_int``."""
        return state.o_int

    def evaluate(self, state: PIDState, y, ref):
        """Motor torque command (N m) and d o_I/dt from the measured state ``y``
        (o, omega, theta_a, omega_a) and ``ref = (o_ref, o_ref_dot, o_ref_ddot)``."""
        u = control(self, y.o, y.omega, y.theta_a, y.omega_a, state.o_int, ref[0], ref[1])
        return u.tau, PIDState(o_int=u.o_int_dot)

    def validate(self, name: str = "controller") -> None:
        """The nominal model must be a valid plant and the gains positive and finite."""
        del name
        validate_plant(self.nominal, name="controller nominal plant", warn=False)
        validate_gains(self.gains)


#: The name this controller has always had in hoopjax.
Controller = GeometricPID


class ControlOutput(NamedTuple):
    tau: jnp.ndarray  #: motor torque applied between hoop and actuator
    tau_u: jnp.ndarray  #: the hoop-equation input, tau_u = input_map * tau (nominal)
    o_int_dot: jnp.ndarray  #: time derivative of the integral state


def control(controller: GeometricPID, o, omega, theta_a, omega_a, o_int, o_ref, o_ref_dot) -> ControlOutput:
    """Evaluate the regularized PID law at one state (elementwise; broadcasts)."""
    p = controller.nominal
    o_e = o - o_ref
    omega_e = omega - (-o_ref_dot / p.r)
    o_int_dot = -o_e - dynamics.christoffel(p, theta_a) * omega_a * o_int
    tau_u = (
        -0.5 * dynamics.hoop_inertia_derivative(p, theta_a) * omega_a * omega_e
        + dynamics.coupling(p) * trig.sin(theta_a) * omega_a**2
        - dynamics.gravity_torque_hoop(p, theta_a, 0.0)
        + pid_torque(controller, theta_a, o_e, omega_e, o_int)
    )
    tau = tau_u / dynamics.input_map(p, theta_a)
    return ControlOutput(tau=tau, tau_u=tau_u, o_int_dot=o_int_dot)


def pid_torque(controller: GeometricPID, theta_a, o_e, omega_e, o_int):
    """tilde_tau_u of eq. (PIDcontroller), exposed for the regularization identity."""
    p, k = controller.nominal, controller.gains
    return -dynamics.hoop_inertia(p, theta_a) * (k.kp * -o_e + k.kd * omega_e + k.ki * o_int)
