"""An ideal torque source with an optional torque limit (the paper's actuator when unlimited)."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from hoopjax._pytree import is_concrete, pytree_dataclass, static_field
from hoopjax.core._actuator import AbstractActuator, Drive
from hoopjax.core._saturation import limit_torque, require_limit


@pytree_dataclass
class TorqueSource(AbstractActuator):
    """Applies the commanded torque exactly, limited to |tau| <= tau_max (N m).

    ``tau_max=None`` (the default) is the paper's unlimited actuator.
    ``smooth=True`` replaces the hard clip with ``tau_max tanh(tau / tau_max)``.
    It has no supply: its power and energy drawn are not modelled (None).
    """

    tau_max: float | None = None
    smooth: bool = static_field(default=False)

    def limit(self, command):
        return limit_torque(command, self.tau_max, self.smooth)

    def without_limit(self):
        return dataclasses.replace(self, tau_max=None)

    def init(self, dtype, shape: tuple = ()):
        del dtype, shape
        return ()

    def drive(self, state, command, w) -> Drive:
        del state
        return Drive(tau=command, state_dot=(), power_in=None, current=jnp.zeros_like(command))

    def validate(self, name: str = "actuator") -> None:
        if self.tau_max is not None and is_concrete(self):
            require_limit(f"{name}: torque limit", self.tau_max)
