"""Simulation: RK4 integrator, the closed-loop step, and rollouts."""

from hoopjax.simulation.integrators import rk4_step
from hoopjax.simulation.state import PAPER_INITIAL_STATE, ClosedLoop, State, as_state
from hoopjax.simulation.step import StepInfo, make_step, step, validate_system, vector_field
from hoopjax.simulation.trajectory import (
    STATUS_NAMES,
    STATUS_NONFINITE,
    STATUS_OK,
    STATUS_SPEED,
    Metrics,
    Trajectory,
    num_steps,
    rollout,
    simulate,
)

__all__ = [
    "PAPER_INITIAL_STATE",
    "STATUS_NAMES",
    "STATUS_NONFINITE",
    "STATUS_OK",
    "STATUS_SPEED",
    "ClosedLoop",
    "Metrics",
    "State",
    "StepInfo",
    "Trajectory",
    "as_state",
    "make_step",
    "num_steps",
    "rk4_step",
    "rollout",
    "simulate",
    "step",
    "validate_system",
    "vector_field",
]
