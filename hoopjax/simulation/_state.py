"""The closed loop's states and the closed-loop system pytree.

The loop is a composition of components, each a pytree of its own
parameters with its own state: the plant (:class:`~hoopjax.model.PlantParams`,
the incline ``beta`` and an optional :class:`~hoopjax.model.Friction`), the
controller (``hoopjax.control``), the actuator (``hoopjax.actuators``), the
sensors (``hoopjax.sensors``) and the timing of the digital controller
(:class:`Timing`). :class:`ClosedLoop` holds one of each.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, NamedTuple

import jax.numpy as jnp

from hoopjax._pytree import pytree_dataclass, static_field
from hoopjax.actuators import TorqueSource
from hoopjax.control import Reference
from hoopjax.model import Friction, PlantParams
from hoopjax.sensors import Sensors


class State(NamedTuple):
    """(o, omega, theta_a, omega_a, o_int); o_dot = -r omega, theta_a_dot = omega_a.

    o: hoop-centre position along the incline (m); omega: hoop angular
    velocity (rad/s); theta_a: actuator angle (0 = centre of mass straight
    below the hoop centre); omega_a: actuator angular velocity; o_int: the
    PID integral state of eq. (IntegratorError) (for another controller, the
    initial value of its integral state, if it has one).
    """

    o: jnp.ndarray
    omega: jnp.ndarray
    theta_a: jnp.ndarray
    omega_a: jnp.ndarray
    o_int: jnp.ndarray


class PlantState(NamedTuple):
    """The plant's own state: (o, omega, theta_a, omega_a), as in :class:`State`."""

    o: jnp.ndarray
    omega: jnp.ndarray
    theta_a: jnp.ndarray
    omega_a: jnp.ndarray


class LoopState(NamedTuple):
    """Everything a closed loop carries from one plant step to the next.

    plant: :class:`PlantState`; controller, actuator, sensors: each
    component's own state; queue: the commands in flight, newest first
    (length delay + 1; the last is the one applied, zero-order held), or ()
    for a continuous controller; key: the PRNG key of the sensor noise;
    energy: the energy drawn from the actuator's supply so far (J, integrated
    with the plant by RK4; () for an actuator without a supply); k: the step
    count (int32), so that t = k dt.
    """

    plant: PlantState
    controller: Any
    actuator: Any
    sensors: Any
    queue: Any
    key: Any
    energy: jnp.ndarray
    k: jnp.ndarray


#: The paper's initial state: o(0) = -2 m, omega(0) = -0.1, theta_a(0) = 0, omega_a(0) = 0.1.
PAPER_INITIAL_STATE = State(o=-2.0, omega=-0.1, theta_a=0.0, omega_a=0.1, o_int=0.0)


def as_state(x, dtype) -> State:
    """A :class:`State` (or a length-5 sequence) as a State of ``dtype`` arrays."""
    if not isinstance(x, State):
        values = tuple(x)
        if len(values) != 5:
            raise ValueError(
                f"an initial state has 5 components (o, omega, theta_a, omega_a, o_int), got {len(values)}"
            )
        x = State(*values)
    return State(*(jnp.asarray(v, dtype=dtype) for v in x))


@pytree_dataclass
class Timing:
    """When the controller runs (static: part of the compiled program).

    ``period_steps``: the control period in plant steps (None: a continuous
    controller, evaluated at every RK4 stage, as in the paper); ``delay``: whole
    control periods between a measurement and the application of its command.
    Build it from a rate with :func:`sampled`.
    """

    period_steps: int | None = static_field(None)
    delay: int = static_field(0)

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
    return Timing(period_steps=steps, delay=delay)


def step_for_rate(rate_hz: float, dt_max: float) -> float:
    """The largest plant step <= ``dt_max`` that divides the control period 1/rate."""
    period = 1.0 / rate_hz
    return period / math.ceil(period / dt_max - 1e-9)


@pytree_dataclass
class Hardware:
    """The loop's components besides plant, controller and reference: one robot's hardware.

    ``actuator`` (default: unlimited ideal torque), ``sensors`` (None: the
    exact state), ``friction`` (None: none), ``timing`` (default: continuous).
    """

    actuator: Any = TorqueSource()
    sensors: Sensors | None = None
    friction: Friction | None = None
    timing: Timing = Timing()


@pytree_dataclass
class ClosedLoop:
    """Everything that defines one closed-loop rollout except its initial state.

    A pytree: batch any leaf (a plant parameter, a gain, the incline ``beta``
    in rad, a reference parameter, a torque limit, a noise level) and vmap
    over it, brax-style. Defaults reproduce the paper's loop: ideal unlimited
    actuator, exact state, no friction, continuous-time controller.
    """

    plant: PlantParams
    controller: Any
    reference: Reference
    beta: float = 0.0
    actuator: Any = TorqueSource()
    sensors: Sensors | None = None
    friction: Friction | None = None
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
