"""The generic core: the closed loop of any plant, its rollout, monitors and integrator.

It imports nothing of any robot. A robot is a folder under ``hoopjax/plants/`` whose
plant implements :class:`AbstractPlant`; its controllers implement :class:`AbstractController`;
actuators (:class:`AbstractActuator`), sensors (:class:`AbstractSensors`) and monitors
(:class:`AbstractMonitor`) are components behind their own interfaces, and a sweep's
distributions of plants implement :class:`AbstractDistribution`.
"""

from hoopjax.core import trig
from hoopjax.core._actuator import AbstractActuator, Drive
from hoopjax.core._controller import AbstractController
from hoopjax.core._distribution import AbstractBox, AbstractDistribution, Case
from hoopjax.core._friction import Friction
from hoopjax.core._gains import Gains, validate_gains
from hoopjax.core._integrators import rk4_step
from hoopjax.core._interface import ControllerInterface, Signal
from hoopjax.core._loop import (
    Signals,
    controller_step,
    init_loop_state,
    loop_step,
    plant_response,
    reported_state,
)
from hoopjax.core._lqr import solve_care
from hoopjax.core._monitor import AbstractMonitor, Observation
from hoopjax.core._monitors import (
    NONFINITE_START_MESSAGE,
    Effort,
    Excursion,
    RolloutError,
    Speed,
    Status,
    Tracking,
    nonfinite_from_the_start,
    raise_on_failure,
)
from hoopjax.core._plant import AbstractPlant, PlantWarning
from hoopjax.core._references import (
    SCENARIO_REFERENCES,
    Reference,
    custom,
    fixed_point,
    linear_velocity,
    sinusoidal,
)
from hoopjax.core._replay import CommandReplay, Dithered, held_response
from hoopjax.core._rollout import (
    DEFAULT_ERROR_LIMIT,
    DEFAULT_OMEGA_A_LIMIT,
    DEFAULT_TAIL_WINDOW,
    MAX_STEPS,
    SETTLE_FLOOR,
    SETTLE_FRACTION,
    STATUS_LOST_TRACK,
    STATUS_NAMES,
    STATUS_NONFINITE,
    STATUS_OK,
    STATUS_SPEED,
    Metrics,
    Trajectory,
    num_steps,
    rollout,
    simulate,
    summarize_run,
)
from hoopjax.core._sensors import AbstractSensors
from hoopjax.core._state import ClosedLoop, Hardware, LoopState, Timing, sampled, step_for_rate
from hoopjax.core._step import make_loop_step, validate_system
from hoopjax.core._torque_source import TorqueSource

__all__ = [
    "DEFAULT_ERROR_LIMIT",
    "DEFAULT_OMEGA_A_LIMIT",
    "DEFAULT_TAIL_WINDOW",
    "MAX_STEPS",
    "NONFINITE_START_MESSAGE",
    "SCENARIO_REFERENCES",
    "SETTLE_FLOOR",
    "SETTLE_FRACTION",
    "STATUS_LOST_TRACK",
    "STATUS_NAMES",
    "STATUS_NONFINITE",
    "STATUS_OK",
    "STATUS_SPEED",
    "AbstractActuator",
    "AbstractBox",
    "AbstractController",
    "AbstractDistribution",
    "AbstractMonitor",
    "AbstractPlant",
    "AbstractSensors",
    "Case",
    "ClosedLoop",
    "CommandReplay",
    "ControllerInterface",
    "Dithered",
    "Drive",
    "Effort",
    "Excursion",
    "Friction",
    "Gains",
    "Hardware",
    "LoopState",
    "Metrics",
    "Observation",
    "PlantWarning",
    "Reference",
    "RolloutError",
    "Signal",
    "Signals",
    "Speed",
    "Status",
    "Timing",
    "TorqueSource",
    "Tracking",
    "Trajectory",
    "controller_step",
    "custom",
    "fixed_point",
    "held_response",
    "init_loop_state",
    "linear_velocity",
    "loop_step",
    "make_loop_step",
    "nonfinite_from_the_start",
    "num_steps",
    "plant_response",
    "raise_on_failure",
    "reported_state",
    "rk4_step",
    "rollout",
    "sampled",
    "simulate",
    "sinusoidal",
    "solve_care",
    "step_for_rate",
    "summarize_run",
    "trig",
    "validate_gains",
    "validate_system",
]
