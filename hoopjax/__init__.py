"""hoopjax: differentiable simulation and gain tuning of hoop robots.

Feedback regularization plus geometric PID for a hoop rolling on an incline
of unknown angle, after Madhushani, Maithripala and Berg. See README.md and
docs/model.md.
"""

from hoopjax.control import (
    Controller,
    Gains,
    Reference,
    custom,
    fixed_point,
    linear_velocity,
    sinusoidal,
)
from hoopjax.model import PlantParams, PlantWarning, cart, pendulum, preset
from hoopjax.simulation import (
    PAPER_INITIAL_STATE,
    ClosedLoop,
    Metrics,
    State,
    Trajectory,
    make_step,
    rollout,
    simulate,
    step,
)

__version__ = "0.1.0"

__all__ = [
    "PAPER_INITIAL_STATE",
    "ClosedLoop",
    "Controller",
    "Gains",
    "Metrics",
    "PlantParams",
    "PlantWarning",
    "Reference",
    "State",
    "Trajectory",
    "cart",
    "custom",
    "fixed_point",
    "linear_velocity",
    "make_step",
    "pendulum",
    "preset",
    "rollout",
    "simulate",
    "sinusoidal",
    "step",
]
