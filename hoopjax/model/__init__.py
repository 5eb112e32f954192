"""Plant model: parameters and equations of motion (paper, Section III)."""

from hoopjax.model import dynamics, lagrangian
from hoopjax.model._friction import Friction, joint_friction_torque, joint_speed, rolling_resistance_torque
from hoopjax.model._params import (
    ACTUATORS,
    PARAM_FIELDS,
    SCALED_FIELDS,
    PlantParams,
    PlantWarning,
    cart,
    max_incline,
    pendulum,
    preset,
    validate_plant,
    warn_if_no_equilibrium,
)

__all__ = [
    "ACTUATORS",
    "PARAM_FIELDS",
    "SCALED_FIELDS",
    "Friction",
    "PlantParams",
    "PlantWarning",
    "cart",
    "dynamics",
    "joint_friction_torque",
    "joint_speed",
    "lagrangian",
    "max_incline",
    "pendulum",
    "preset",
    "rolling_resistance_torque",
    "validate_plant",
    "warn_if_no_equilibrium",
]
