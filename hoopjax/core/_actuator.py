"""What the closed loop asks of an actuator (the interface every actuator implements).

An actuator is a frozen pytree of its parameters. It acts elementwise on the
command, whose shape is the plant's ``command_shape``:

- ``limit(command) -> command``: the command limit applied where the command is
  issued (every RK4 stage for a continuous controller, each control instant for
  a sampled one, before the delay line).
- ``init(dtype) -> state``: its continuous internal state (``()`` if none).
- ``drive(state, command, w) -> Drive``: the torque it applies at joint speed
  ``w`` (rad/s, from the plant) given the command in effect, and the time
  derivative of its state; evaluated at every RK4 stage.
- ``reflected_inertia()``: the inertia it adds to the joint (kg m^2), or None;
- ``without_limit()``: itself without the command limit (where the controller applies it).

and ``validate()`` / ``validate_step(dt)`` for boundary checks on concrete values.
"""

from __future__ import annotations

import abc
from typing import Any, NamedTuple

import jax.numpy as jnp


class Drive(NamedTuple):
    """An actuator's output at one instant."""

    tau: jnp.ndarray  #: N m, torque on the joint (for the hoop: + on the hoop, - on the actuator)
    state_dot: Any  #: derivative of the actuator's continuous state
    power_in: jnp.ndarray | None  #: W, power drawn from the supply (V I), None without one
    current: jnp.ndarray  #: A, motor current (0 for an ideal torque source)


class AbstractActuator(abc.ABC):
    """Turns the controller's command into torque on the plant's joint."""

    @abc.abstractmethod
    def limit(self, command):
        """The command as the actuator accepts it (its torque limit applied)."""

    @abc.abstractmethod
    def init(self, dtype, shape: tuple = ()) -> Any:
        """The actuator's continuous state at t = 0 (``()`` if none), for a command of ``shape``
        (the plant's :attr:`~hoopjax.core.AbstractPlant.command_shape`: one motor per element)."""

    @abc.abstractmethod
    def drive(self, state, command, w) -> Drive:
        """Torque, state derivative, supply power and current under ``command`` at joint speed ``w``."""

    def reflected_inertia(self):
        """Inertia added to the joint (kg m^2), or None (default)."""
        return None

    def without_limit(self) -> AbstractActuator:
        """This actuator with its command limit taken out (for a controller that applies the
        limit itself, as exported C does). Default: the actuator itself, for one without a limit."""
        return self

    def validate(self, name: str = "actuator") -> None:
        """ValueError for impossible concrete parameters (default: none)."""
        del name

    def validate_step(self, dt: float) -> None:
        """ValueError when the plant step ``dt`` (s) is too long for the actuator's own dynamics."""
        del dt
