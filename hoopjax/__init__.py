"""hoopjax: differentiable simulation and gain tuning of hoop robots.

Feedback regularization plus geometric PID for a hoop rolling on an incline
of unknown angle, after Madhushani, Maithripala and Berg, with the hardware
in the loop: torque limits, DC gear motors, friction, sampled control with
delay, and sensors. See README.md and docs/.

The public names below load on first use (PEP 562), so that the command line
answers ``--help`` without starting JAX.
"""

from __future__ import annotations

import importlib

__version__ = "0.3.0"

_EXPORTS = {
    "hoopjax.actuators": ("DCMotor", "TorqueSource"),
    "hoopjax.control": (
        "LQI", "Controller", "Gains", "GeometricPID", "Reference", "custom", "fixed_point",
        "linear_velocity", "lqi", "sinusoidal",
    ),
    "hoopjax.model": ("Friction", "PlantParams", "PlantWarning", "cart", "pendulum", "preset"),
    "hoopjax.sensors": ("Noise", "Sensors"),
    "hoopjax.core": (
        "AbstractActuator", "AbstractController", "AbstractMonitor", "AbstractPlant", "AbstractSensors",
    ),
    "hoopjax.simulation": (
        "PAPER_INITIAL_STATE", "ClosedLoop", "Hardware", "Hoop", "LoopState", "Metrics", "PlantState",
        "RolloutError", "State", "Status", "Timing", "Trajectory", "init_loop_state", "make_loop_step",
        "closed_loop", "make_step", "rollout", "sampled", "simulate", "step",
    ),
}  # fmt: skip
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}
_SUBPACKAGES = (
    "actuators",
    "conditions",
    "control",
    "core",
    "plants",
    "model",
    "sensors",
    "simulation",
    "sweeps",
    "utils",
    "robot",
)

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name in _WHERE:
        value = getattr(importlib.import_module(_WHERE[name]), name)
        globals()[name] = value  # later lookups skip this function
        return value
    if name in _SUBPACKAGES:
        return importlib.import_module(f"hoopjax.{name}")
    raise AttributeError(f"module 'hoopjax' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_WHERE, *_SUBPACKAGES])
