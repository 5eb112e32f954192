"""What a rollout asks of a monitor: running metrics with no state beyond their accumulator.

A monitor is a frozen pytree with three methods:

- ``init(zero) -> acc``, with ``zero`` a zero scalar of the rollout's dtype;
- ``update(acc, obs: Observation, alive) -> acc``, called at every plant step
  with the sample at the step's start; ``alive`` is False once the rollout has
  failed (a monitor should then keep its value);
- ``finish(acc, last: Observation, alive, dt) -> result``, with the sample at
  the end time: a dict of named results.

``rollout(..., monitors=(m1, m2))`` runs monitors beside the built-in ones and
returns their results in ``Metrics.extra``. Memory is independent of the number
of steps.
"""

from __future__ import annotations

import abc
from typing import Any, NamedTuple

import jax.numpy as jnp


class Observation(NamedTuple):
    """One sample of the loop, at the start of plant step ``k`` (time ``t``).

    ``plant``: the plant's state; ``signals``: the loop's
    :class:`~hoopjax.core.Signals`; and what the plant says of them: ``error``, the
    tracking error's magnitude (m, :meth:`~hoopjax.core.AbstractPlant.tracking_error`);
    ``position``, the output coordinate whose peak is reported
    (:meth:`~hoopjax.core.AbstractPlant.progress`); ``speed``, the actuator's speed
    (rad/s, :meth:`~hoopjax.core.AbstractPlant.actuator_speed`); ``excursion``, how far toward
    its failure mode the robot is (in [0, 1], :meth:`~hoopjax.core.AbstractPlant.excursion`).
    """

    k: jnp.ndarray
    t: jnp.ndarray
    plant: Any
    signals: Any
    error: jnp.ndarray
    position: jnp.ndarray
    speed: jnp.ndarray
    excursion: jnp.ndarray


class AbstractMonitor(abc.ABC):
    """A running metric of a rollout."""

    @abc.abstractmethod
    def init(self, zero) -> Any:
        """The accumulator at t = 0."""

    @abc.abstractmethod
    def update(self, acc, obs: Observation, alive) -> Any:
        """The accumulator after the sample ``obs`` (kept unchanged where not ``alive``)."""

    @abc.abstractmethod
    def finish(self, acc, last: Observation, alive, dt) -> dict:
        """The named results, given the sample at the end time."""
