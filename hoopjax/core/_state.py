"""The closed loop's state and the closed-loop system pytree.

The loop is a composition of components, each a pytree of its own parameters
with its own state, each behind its interface: the plant (:class:`~hoopjax.core.AbstractPlant`:
the true robot and its environment), the controller (:class:`~hoopjax.core.AbstractController`),
the actuator (:class:`~hoopjax.core.AbstractActuator`), the sensors
(:class:`~hoopjax.core.AbstractSensors`), the plant's dissipative loads (``friction``,
of the plant's own type) and the timing of the digital controller
(:class:`Timing`). :class:`ClosedLoop` holds one of each.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, NamedTuple

import jax.numpy as jnp

from hoopjax._pytree import pytree_dataclass, static_field
from hoopjax.core._actuator import AbstractActuator
from hoopjax.core._controller import AbstractController
from hoopjax.core._plant import AbstractPlant
from hoopjax.core._references import Reference
from hoopjax.core._sensors import AbstractSensors
from hoopjax.core._torque_source import TorqueSource


class LoopState(NamedTuple):
    """Everything a closed loop carries from one plant step to the next.

    plant: the plant's own state; controller, actuator, sensors: each
    component's own state; queue: the commands in flight, newest first
    (length delay + 1; the last is the one applied, zero-order held), or ()
    for a continuous controller; key: the PRNG key of the sensor noise;
    energy: the energy drawn from the actuator's supply so far (J, integrated
    with the plant by RK4; () for an actuator without a supply); k: the step
    count (int32), so that t = k dt.
    """

    plant: Any
    controller: Any
    actuator: Any
    sensors: Any
    queue: Any
    key: Any
    energy: Any
    k: jnp.ndarray


@pytree_dataclass
class Timing:
    """When the controller runs (static: part of the compiled program).

    ``period_steps``: the control period in plant steps (None: a continuous
    controller, evaluated at every RK4 stage, as in the paper); ``delay``: whole
    control periods between a measurement and the application of its command;
    ``dt``: the plant step (s) the period was counted in, set by :func:`sampled`, so that
    a rollout at another step (which would change the rate) is refused. Build it from a
    rate with :func:`sampled`.
    """

    period_steps: int | None = static_field(default=None)
    delay: int = static_field(default=0)
    dt: float | None = static_field(default=None)

    @property
    def sampled(self) -> bool:
        return self.period_steps is not None


def sampled(rate_hz: float, dt: float, delay: int = 0) -> Timing:
    """A controller run at ``rate_hz`` with a plant step ``dt`` (s) and ``delay`` periods of latency.

    The control period 1/rate must be an integer multiple of ``dt`` (to 1e-9).
    """
    if isinstance(delay, bool) or not isinstance(delay, int) or delay < 0:
        raise ValueError(f"delay must be a non-negative whole number of control periods, got {delay!r}")
    if not (isinstance(rate_hz, (int, float)) and math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"control rate must be positive and finite, got {rate_hz!r} Hz")
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be positive and finite, got {dt!r}")
    ratio = 1.0 / (rate_hz * dt)
    if ratio >= 2**31:
        raise ValueError(
            f"control period 1/{rate_hz:g} Hz is {ratio:.3g} plant steps, more than a rollout can count"
        )
    steps = round(ratio)
    if steps < 1 or abs(ratio - steps) > 1e-9 * max(1.0, ratio):
        raise ValueError(
            f"the control period 1/{rate_hz:g} Hz = {1 / rate_hz:g} s is not a whole multiple of "
            f"dt = {dt:g} s (it is {ratio:.6g} steps); choose dt = {step_for_rate(rate_hz, dt):g} s "
            "or another rate"
        )
    return Timing(period_steps=steps, delay=delay, dt=float(dt))


def step_for_rate(rate_hz: float, dt_max: float) -> float:
    """The largest plant step <= ``dt_max`` that divides the control period 1/rate."""
    period = 1.0 / rate_hz
    return period / math.ceil(period / dt_max - 1e-9)


@pytree_dataclass
class Hardware:
    """The loop's components besides plant, controller and reference: one robot's hardware.

    ``actuator`` (default: unlimited ideal torque), ``sensors`` (None: the
    exact state), ``friction`` (the plant's dissipative loads, of the plant's own
    type; None: none), ``timing`` (default: continuous).
    """

    actuator: AbstractActuator = TorqueSource()
    sensors: AbstractSensors | None = None
    friction: Any = None
    timing: Timing = Timing()


@pytree_dataclass
class ClosedLoop:
    """Everything that defines one closed-loop rollout except its initial state.

    A pytree: batch any leaf (a plant parameter, the incline, a gain, a reference
    parameter, a torque limit, a noise level) and vmap over it, brax-style.
    Defaults reproduce the paper's loop: ideal unlimited actuator, exact state,
    no friction, continuous-time controller.
    """

    plant: AbstractPlant
    controller: AbstractController
    reference: Reference
    actuator: AbstractActuator = TorqueSource()
    sensors: AbstractSensors | None = None
    friction: Any = None
    timing: Timing = Timing()

    @property
    def hardware(self) -> Hardware:
        return Hardware(
            actuator=self.actuator, sensors=self.sensors, friction=self.friction, timing=self.timing
        )

    def with_hardware(self, hardware: Hardware) -> ClosedLoop:
        return dataclasses.replace(
            self,
            actuator=hardware.actuator,
            sensors=hardware.sensors,
            friction=hardware.friction,
            timing=hardware.timing,
        )
