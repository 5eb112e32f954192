"""References and the hoop's controllers (paper, Section IV), as they have always been imported.

A facade: references are the core's (:mod:`hoopjax.core`), the controllers the hoop's
(:mod:`hoopjax.plants.hoop`). Every controller implements
:class:`hoopjax.core.AbstractController` (``init``, ``evaluate``, optionally
``integral``, ``discrete_update`` and ``validate``). :class:`GeometricPID` (the
paper's, also named ``Controller``) and :class:`LQI` (linear state feedback with
integral action) are the hoop's.
"""

from hoopjax.core import (
    SCENARIO_REFERENCES,
    AbstractController,
    Reference,
    custom,
    fixed_point,
    linear_velocity,
    sinusoidal,
)
from hoopjax.plants.hoop import (
    DEFAULT_Q,
    DEFAULT_R,
    LQI,
    Controller,
    ControlOutput,
    Gains,
    GeometricPID,
    LQIState,
    PIDState,
    control,
    linearization,
    lqi,
    pid_torque,
    solve_care,
    validate_gains,
)

__all__ = [
    "DEFAULT_Q",
    "DEFAULT_R",
    "LQI",
    "SCENARIO_REFERENCES",
    "AbstractController",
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
