"""Control: references and the feedback-regularized geometric PID (paper, Section IV)."""

from hoopjax.control.pid import Controller, ControlOutput, Gains, control, pid_torque, validate_gains
from hoopjax.control.references import (
    SCENARIO_REFERENCES,
    Reference,
    custom,
    fixed_point,
    linear_velocity,
    sinusoidal,
)

__all__ = [
    "SCENARIO_REFERENCES",
    "ControlOutput",
    "Controller",
    "Gains",
    "Reference",
    "control",
    "custom",
    "fixed_point",
    "linear_velocity",
    "pid_torque",
    "sinusoidal",
    "validate_gains",
]
