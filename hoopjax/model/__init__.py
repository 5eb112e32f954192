"""Plant model: parameters and equations of motion (paper, Section III)."""

from hoopjax.model import dynamics, lagrangian
from hoopjax.model.friction import Friction
from hoopjax.model.params import (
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
    "lagrangian",
    "max_incline",
    "pendulum",
    "preset",
    "validate_plant",
    "warn_if_no_equilibrium",
]
