"""What the closed loop asks of an actuator (the interface every actuator implements).

An actuator is a frozen pytree of its parameters with four methods:

- ``limit(command) -> command``: the command limit applied where the command is
  issued (every RK4 stage for a continuous controller, each control instant for
  a sampled one, before the delay line).
- ``init(dtype) -> state``: its continuous internal state (``()`` if none).
- ``drive(state, command, w) -> Drive``: the torque it applies at joint speed
  ``w = omega - omega_a`` (rad/s) given the command in effect, and the time
  derivative of its state; evaluated at every RK4 stage.
- ``reflected_inertia()``: the inertia it adds to the joint (kg m^2), or None.

and ``validate()`` for boundary checks on concrete values.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax.numpy as jnp


class Drive(NamedTuple):
    """An actuator's output at one instant."""

    tau: jnp.ndarray  #: N m, torque on the joint (+ on the hoop, - on the actuator)
    state_dot: Any  #: derivative of the actuator's continuous state
    power_in: jnp.ndarray | None  #: W, power drawn from the supply (V I), None without one
    current: jnp.ndarray  #: A, motor current (0 for an ideal torque source)
