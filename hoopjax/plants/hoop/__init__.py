"""The hoop robot (Madhushani, Maithripala and Berg): everything specific to it, in one folder.

Its parameters and equations of motion (paper, Section III; :mod:`.dynamics`, checked
against :mod:`.lagrangian`), friction, the plant the core simulates (:class:`Hoop`), its
controllers (the regularized geometric PID of Section IV and an LQI baseline), the
paper's gain conditions, scenarios, reproduction and animation.
"""

from hoopjax.plants.hoop import dynamics, lagrangian
from hoopjax.plants.hoop._api import StepInfo, closed_loop, make_step, simulate, step, vector_field
from hoopjax.plants.hoop._friction import (
    Friction,
    joint_friction_torque,
    joint_speed,
    rolling_resistance_torque,
)
from hoopjax.plants.hoop._lqi import DEFAULT_Q, DEFAULT_R, LQI, LQIState, linearization, lqi, solve_care
from hoopjax.plants.hoop._params import (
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
from hoopjax.plants.hoop._pid import (
    Controller,
    ControlOutput,
    Gains,
    GeometricPID,
    PIDState,
    control,
    pid_torque,
    validate_gains,
)
from hoopjax.plants.hoop._plant import PAPER_INITIAL_STATE, Hoop, PlantState, State, as_state

#: The plant class the registry names ``hoop``.
PLANT = Hoop

__all__ = [
    "ACTUATORS",
    "DEFAULT_Q",
    "DEFAULT_R",
    "LQI",
    "PAPER_INITIAL_STATE",
    "PARAM_FIELDS",
    "PLANT",
    "SCALED_FIELDS",
    "ControlOutput",
    "Controller",
    "Friction",
    "Gains",
    "GeometricPID",
    "Hoop",
    "LQIState",
    "PIDState",
    "PlantParams",
    "PlantState",
    "PlantWarning",
    "State",
    "StepInfo",
    "as_state",
    "cart",
    "closed_loop",
    "control",
    "dynamics",
    "joint_friction_torque",
    "joint_speed",
    "lagrangian",
    "linearization",
    "lqi",
    "make_step",
    "max_incline",
    "pendulum",
    "pid_torque",
    "preset",
    "rolling_resistance_torque",
    "simulate",
    "solve_care",
    "step",
    "validate_gains",
    "validate_plant",
    "vector_field",
    "warn_if_no_equilibrium",
]
