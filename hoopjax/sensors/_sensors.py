r"""What the controller measures: noise, encoder quantization and velocity estimation.

Read at each control instant ``t_k`` (sensors need a sampled controller). With
``Q(x) = Delta round(x / Delta)``, ``Delta = 2 pi / counts`` the encoder
resolution, and ``n_k`` independent standard normals:

.. math::

    \hat\theta_k = Q(\theta_k + \sigma_\theta n_k), \qquad \theta = -o / r

for the hoop angle (reported as ``o = -r theta_hat``) and the actuator angle.
Velocities are either *measured*, ``omega_hat = omega + sigma_omega n``, or
*estimated* from the quantized angles by a first-order filtered difference
over the control period ``T_c``,

.. math:: v_k = v_{k-1} + \alpha\Big(\frac{\hat\theta_k - \hat\theta_{k-1}}{T_c} - v_{k-1}\Big),
          \qquad \alpha = \frac{T_c}{\tau_f + T_c},

plus the velocity noise (``tau_f = 0``: the raw difference). At the first
instant there is no earlier reading: the estimate is the true initial
velocity, so a robot at rest starts with a zero estimate. The noise of instant ``k`` comes
from ``fold_in(key, k)``: the same key gives the same measurements whatever
the batch, chunking or device count.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hoopjax._pytree import is_concrete, pytree_dataclass, static_field
from hoopjax._validate import require_finite
from hoopjax.core import AbstractSensors

VELOCITY_MODES = ("measured", "estimated")


class SensorState(NamedTuple):
    """The estimator's memory: last measured angles, filtered rates, and whether there has
    been a reading yet (1.0 after the first instant)."""

    angles: tuple
    rates: tuple
    started: jnp.ndarray


@pytree_dataclass
class Sensors(AbstractSensors):
    """Sensor model. ``noise``: the plant's ``Noise`` (a NamedTuple of standard deviations, one
    per measured channel, in SI units; the hoop's :class:`hoopjax.plants.hoop.Noise`) or None,
    read through :meth:`hoopjax.core.AbstractPlant.channel_noise`; ``encoder_counts``: counts per
    revolution of every angle encoder, or None (exact angles); ``velocity``
    (static): ``"measured"`` or ``"estimated"``; ``filter_time``: s, the
    estimator's first-order time constant.

    It reads the plant through its channels (:meth:`hoopjax.core.AbstractPlant.sensor_channels`:
    for the hoop, the angles ``theta = -o/r`` and ``theta_a`` and their rates).
    """

    noise: NamedTuple | None = None
    encoder_counts: float | None = None
    velocity: str = static_field(default="measured")
    filter_time: float = 0.0

    def init(self, plant, x) -> SensorState:
        """Estimator state at t = 0 from the true initial state."""
        angles, rates = plant.sensor_channels(x)
        return SensorState(
            angles=tuple(self._quantize(a) for a in angles),
            rates=tuple(rates),
            started=jnp.zeros_like(angles[0]),
        )

    def _quantize(self, angle):
        if self.encoder_counts is None:
            return angle
        step = 2.0 * jnp.pi / self.encoder_counts
        return step * jnp.floor(angle / step + 0.5)  # the nearest count

    def measure(self, state: SensorState, plant, x, key, period):
        """(measured plant state, new estimator state) at one control instant.

        Channel i's angle takes standard normal ``n[2i]``, its rate ``n[2i + 1]`` (a plant may
        have more rates than angles).
        """
        angles, rates = plant.sensor_channels(x)
        angles, rates = list(angles), list(rates)
        if self.noise is not None:
            angle_sigma, rate_sigma = plant.channel_noise(self.noise)
            n = jax.random.normal(key, (2 * max(len(angles), len(rates)),), jnp.result_type(angles[0]))
            angles = [
                a + sigma * n[2 * i] for i, (a, sigma) in enumerate(zip(angles, angle_sigma, strict=True))
            ]
        angles = [self._quantize(a) for a in angles]
        if self.velocity == "estimated":
            alpha = period / (self.filter_time + period)
            first = state.started == 0
            rates = [
                jnp.where(first, v_prev, v_prev + alpha * ((a - a_prev) / period - v_prev))
                for a, a_prev, v_prev in zip(angles, state.angles, state.rates, strict=True)
            ]
        new_state = SensorState(tuple(angles), tuple(rates), started=jnp.ones_like(state.started))
        if self.noise is not None:
            rates = [
                v + sigma * n[2 * i + 1] for i, (v, sigma) in enumerate(zip(rates, rate_sigma, strict=True))
            ]
        return plant.from_channels(tuple(angles), tuple(rates), x), new_state

    def validate_plant(self, plant) -> None:
        """Estimated velocities need rates that are the angles' derivatives
        (:attr:`hoopjax.core.AbstractPlant.velocities_from_angles`)."""
        if self.velocity == "estimated" and not plant.velocities_from_angles:
            raise ValueError(
                f"the {plant.name or type(plant).__name__}'s rates are not its angles' derivatives (its "
                "attitude is a rotation vector): give it measured velocities (gyros), not estimated ones"
            )

    def validate(self, name: str = "sensors") -> None:
        if self.velocity not in VELOCITY_MODES:
            raise ValueError(
                f"{name}: velocity must be one of {', '.join(VELOCITY_MODES)}, got {self.velocity!r}"
            )
        if not is_concrete(self):
            return
        if self.noise is not None:
            for channel, value in self.noise._asdict().items():
                array = require_finite(f"{name}: noise {channel}", value)
                if np.any(array < 0):
                    raise ValueError(f"{name}: noise {channel} must be non-negative, got {array.min():g}")
        if self.encoder_counts is not None:
            counts = require_finite(f"{name}: encoder counts", self.encoder_counts)
            if np.any(counts < 1):
                raise ValueError(
                    f"{name}: encoder counts must be at least 1 per revolution, got {counts.min():g}"
                )
        array = require_finite(f"{name}: filter time", self.filter_time)
        if np.any(array < 0):
            raise ValueError(f"{name}: filter time must be non-negative, got {array.min():g}")
