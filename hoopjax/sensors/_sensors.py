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

VELOCITY_MODES = ("measured", "estimated")
CHANNELS = ("o", "omega", "theta_a", "omega_a")


class Noise(NamedTuple):
    """Standard deviations of the additive Gaussian noise per channel (SI units)."""

    o: float = 0.0  #: m
    omega: float = 0.0  #: rad/s
    theta_a: float = 0.0  #: rad
    omega_a: float = 0.0  #: rad/s


class SensorState(NamedTuple):
    """The estimator's memory: last measured angles, filtered velocities, and whether
    there has been a reading yet (1.0 after the first instant)."""

    theta: jnp.ndarray
    theta_a: jnp.ndarray
    omega: jnp.ndarray
    omega_a: jnp.ndarray
    started: jnp.ndarray


@pytree_dataclass
class Sensors:
    """Sensor model. ``noise``: :class:`Noise` or None; ``encoder_counts``: counts per
    revolution of both angle encoders, or None (exact angles); ``velocity``
    (static): ``"measured"`` or ``"estimated"``; ``filter_time``: s, the
    estimator's first-order time constant."""

    noise: Noise | None = None
    encoder_counts: float | None = None
    velocity: str = static_field("measured")
    filter_time: float = 0.0

    def init(self, plant_state, r):
        """Estimator state at t = 0 from the true initial state."""
        return SensorState(
            theta=self._quantize(-plant_state.o / r),
            theta_a=self._quantize(plant_state.theta_a),
            omega=plant_state.omega,
            omega_a=plant_state.omega_a,
            started=jnp.zeros_like(plant_state.o),
        )

    def _quantize(self, angle):
        if self.encoder_counts is None:
            return angle
        step = 2.0 * jnp.pi / self.encoder_counts
        return step * jnp.floor(angle / step + 0.5)  # the nearest count

    def measure(self, state: SensorState, plant_state, r, key, period):
        """(measured plant state, new estimator state) at one control instant."""
        o, omega, theta_a, omega_a = plant_state
        theta = -o / r
        if self.noise is not None:
            n = jax.random.normal(key, (4,), jnp.result_type(o))
            theta = theta + self.noise.o / r * n[0]
            theta_a = theta_a + self.noise.theta_a * n[2]
        theta, theta_a = self._quantize(theta), self._quantize(theta_a)
        if self.velocity == "estimated":
            alpha = period / (self.filter_time + period)
            first = state.started == 0
            omega = jnp.where(
                first, state.omega, state.omega + alpha * ((theta - state.theta) / period - state.omega)
            )
            omega_a = jnp.where(
                first,
                state.omega_a,
                state.omega_a + alpha * ((theta_a - state.theta_a) / period - state.omega_a),
            )
        new_state = SensorState(theta, theta_a, omega, omega_a, started=jnp.ones_like(state.started))
        if self.noise is not None:
            omega = omega + self.noise.omega * n[1]
            omega_a = omega_a + self.noise.omega_a * n[3]
        return type(plant_state)(-r * theta, omega, theta_a, omega_a), new_state

    def validate(self, name: str = "sensors") -> None:
        if self.velocity not in VELOCITY_MODES:
            raise ValueError(
                f"{name}: velocity must be one of {', '.join(VELOCITY_MODES)}, got {self.velocity!r}"
            )
        if not is_concrete(self):
            return
        if self.noise is not None:
            for channel, value in zip(CHANNELS, self.noise, strict=True):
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
