"""hoopjax: differentiable simulation and gain tuning of hoop robots.

Feedback regularization plus geometric PID for a hoop rolling on an incline
of unknown angle, after Madhushani, Maithripala and Berg, with the hardware
in the loop: torque limits, DC gear motors, friction, sampled control with
delay, and sensors. See README.md and docs/.
"""

from hoopjax.actuators import DCMotor, TorqueSource
from hoopjax.control import (
    LQI,
    Controller,
    Gains,
    GeometricPID,
    Reference,
    custom,
    fixed_point,
    linear_velocity,
    lqi,
    sinusoidal,
)
from hoopjax.model import Friction, PlantParams, PlantWarning, cart, pendulum, preset
from hoopjax.sensors import Noise, Sensors
from hoopjax.simulation import (
    PAPER_INITIAL_STATE,
    ClosedLoop,
    Hardware,
    LoopState,
    Metrics,
    PlantState,
    RolloutError,
    State,
    Status,
    Timing,
    Trajectory,
    init_loop_state,
    make_loop_step,
    make_step,
    rollout,
    sampled,
    simulate,
    step,
)

__version__ = "0.2.0"

__all__ = [
    "LQI",
    "PAPER_INITIAL_STATE",
    "ClosedLoop",
    "Controller",
    "DCMotor",
    "Friction",
    "Gains",
    "GeometricPID",
    "Hardware",
    "LoopState",
    "Metrics",
    "Noise",
    "PlantParams",
    "PlantState",
    "PlantWarning",
    "Reference",
    "RolloutError",
    "Sensors",
    "State",
    "Status",
    "Timing",
    "TorqueSource",
    "Trajectory",
    "cart",
    "custom",
    "fixed_point",
    "init_loop_state",
    "linear_velocity",
    "lqi",
    "make_loop_step",
    "make_step",
    "pendulum",
    "preset",
    "rollout",
    "sampled",
    "simulate",
    "sinusoidal",
    "step",
]
