"""What the closed loop asks of a controller (the interface every controller implements).

A controller is a frozen pytree of its parameters (the optax/gymnax pattern):

- ``init(x0) -> state``: its own state at t = 0, from the user's initial state;
- ``evaluate(state, y, ref) -> (command, state_dot)``: the command (N m, the plant's
  ``command_shape``) and the time derivative of its state, from the measured plant
  state ``y`` and ``ref = (position, velocity, acceleration)`` of the reference.

A continuous controller is integrated with the plant (RK4). A sampled one is
advanced at each control instant by :meth:`AbstractController.discrete_update`: forward
Euler over the control period by default; a controller with a discrete law of
its own (a digital filter) overrides it.
"""

from __future__ import annotations

import abc
from typing import Any, ClassVar

import jax
import jax.numpy as jnp


class AbstractController(abc.ABC):
    """A control law and its own state. Subclasses are frozen pytree dataclasses."""

    #: The law's name in a run's recorded configuration (``"pid"``, ``"lqi"``, ...; "" for none).
    law: ClassVar[str] = ""

    @abc.abstractmethod
    def init(self, x0) -> Any:
        """The controller's state at t = 0."""

    @abc.abstractmethod
    def evaluate(self, state, y, ref) -> tuple[Any, Any]:
        """``(command, state_dot)`` from the measurement ``y`` and the reference ``ref``."""

    def discrete_update(self, state, state_dot, period):
        """The state at the next control instant: forward Euler, ``state + period * state_dot``."""
        return jax.tree_util.tree_map(lambda c, d: c + period * d, state, state_dot)

    def integral(self, state):
        """The integral state a trajectory reports (zero for a controller without one)."""
        del state
        return jnp.zeros(())

    def validate(self, name: str = "controller") -> None:
        """ValueError for impossible concrete parameters (default: none)."""
        del name
