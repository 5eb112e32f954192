"""Control: references and controllers (paper, Section IV).

A controller is a frozen pytree of its parameters with two methods (the
optax/gymnax pattern):

- ``init(x0) -> state``: its own state at t = 0 (from the initial :class:`State`,
  whose ``o_int`` entry is the initial integral state);
- ``evaluate(state, y, ref) -> (tau_command, state_dot)``: the torque command
  (N m) and the time derivative of its state, from the measured plant state
  ``y = (o, omega, theta_a, omega_a)`` and ``ref = (o_ref, o_ref_dot, o_ref_ddot)``;
- optionally ``integral(state)`` (reported as ``State.o_int``) and ``validate()``
  (boundary checks).

A continuous controller is integrated with the plant (RK4); a sampled one
advances its state by a forward-Euler step over the control period.
:class:`GeometricPID` (the paper's, also named ``Controller``) and
:class:`LQI` (linear state feedback with integral action) implement it.
"""

from hoopjax.control._lqi import DEFAULT_Q, DEFAULT_R, LQI, LQIState, linearization, lqi, solve_care
from hoopjax.control._pid import (
    Controller,
    ControlOutput,
    Gains,
    GeometricPID,
    PIDState,
    control,
    pid_torque,
    validate_gains,
)
from hoopjax.control._references import (
    SCENARIO_REFERENCES,
    Reference,
    custom,
    fixed_point,
    linear_velocity,
    sinusoidal,
)

__all__ = [
    "DEFAULT_Q",
    "DEFAULT_R",
    "LQI",
    "SCENARIO_REFERENCES",
    "ControlOutput",
    "Controller",
    "Gains",
    "GeometricPID",
    "LQIState",
    "PIDState",
    "Reference",
    "control",
    "custom",
    "fixed_point",
    "linear_velocity",
    "linearization",
    "lqi",
    "pid_torque",
    "sinusoidal",
    "solve_care",
    "validate_gains",
]
