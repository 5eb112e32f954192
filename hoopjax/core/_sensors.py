"""What the closed loop asks of a sensor model (read at each control instant).

A sensor model is a frozen pytree with

- ``init(plant, x) -> state``: its memory at t = 0 from the true initial state;
- ``measure(state, plant, x, key, period) -> (y, state)``: the measured plant state
  ``y`` and its new memory, with ``key`` the PRNG key of this instant and ``period``
  the control period (s). It reads the plant through the plant's sensor channels
  (:meth:`~hoopjax.core.AbstractPlant.sensor_channels`).
"""

from __future__ import annotations

import abc
from typing import Any


class AbstractSensors(abc.ABC):
    """Sensors between the plant and a sampled controller."""

    @abc.abstractmethod
    def init(self, plant, x) -> Any:
        """The sensors' memory at t = 0."""

    @abc.abstractmethod
    def measure(self, state, plant, x, key, period) -> tuple[Any, Any]:
        """``(measured plant state, new memory)`` at one control instant."""

    def validate(self, name: str = "sensors") -> None:
        """ValueError for impossible concrete parameters (default: none)."""
        del name

    def validate_plant(self, plant) -> None:
        """ValueError where the sensors cannot read ``plant`` as asked (default: none)."""
        del plant
