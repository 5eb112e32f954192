"""The boundary checks of a closed loop and its pure, jittable step (brax-style)."""

from __future__ import annotations

import jax.numpy as jnp

from hoopjax._pytree import is_concrete
from hoopjax._validate import require_positive
from hoopjax.core._actuator import AbstractActuator
from hoopjax.core._controller import AbstractController
from hoopjax.core._loop import loop_step
from hoopjax.core._plant import AbstractPlant
from hoopjax.core._sensors import AbstractSensors
from hoopjax.core._state import ClosedLoop


def _require_component(role: str, value, interface: type) -> None:
    if not isinstance(value, interface):
        raise ValueError(
            f"{role} must implement {interface.__module__.split('._')[0]}.{interface.__name__} "
            f"(subclass it), got {type(value).__name__}"
        )


def require_interfaces(system: ClosedLoop) -> None:
    """ValueError unless ``system`` is a ClosedLoop whose components subclass their interfaces
    (works on traced values too: it inspects types only)."""
    if not isinstance(system, ClosedLoop):
        raise ValueError(f"system must be a ClosedLoop, got {type(system).__name__}")
    _require_component("controller", system.controller, AbstractController)
    _require_component("plant", system.plant, AbstractPlant)
    _require_component("actuator", system.actuator, AbstractActuator)
    if system.sensors is not None:
        _require_component("sensors", system.sensors, AbstractSensors)


def _validate_reference(system: ClosedLoop) -> None:
    """The reference gives the plant's reference shape at t = 0 (traced once, not run)."""
    import jax

    if not is_concrete(system.reference):
        return
    try:
        out = jax.eval_shape(system.reference, jnp.zeros((), jnp.float32))
    except Exception as exc:  # a custom reference that cannot be evaluated at all
        raise ValueError(f"reference: cannot be evaluated at t = 0: {str(exc).splitlines()[0]}") from None
    expected = type(system.plant).reference_shape
    shapes = [leaf.shape for leaf in jax.tree_util.tree_leaves(out)]
    if shapes != [expected]:
        raise ValueError(
            f"reference: a {type(system.plant).__name__} follows a reference of shape {expected}, "
            f"but the reference gives {shapes[0] if len(shapes) == 1 else shapes} at t = 0"
        )


def validate_system(system: ClosedLoop, dt=None, n_steps: int | None = None) -> None:
    """Boundary checks on concrete inputs: ValueError for impossible ones, warnings otherwise.

    Every component must implement its interface (:class:`~hoopjax.core.AbstractPlant`,
    :class:`~hoopjax.core.AbstractController`, :class:`~hoopjax.core.AbstractActuator`,
    :class:`~hoopjax.core.AbstractSensors`) and then checks its own values. With ``dt`` (s),
    also the checks that depend on the plant step (a motor's electrical time constant);
    with ``n_steps``, that the first command arrives within the run.
    """
    require_interfaces(system)
    system.controller.validate()  # first: a bad nominal model is named as written
    _validate_reference(system)
    system.plant.validate()
    system.actuator.validate()
    if system.friction is not None:
        system.friction.validate()
    timing = system.timing
    if timing.sampled:
        if (
            isinstance(timing.period_steps, bool)
            or not isinstance(timing.period_steps, int)
            or timing.period_steps < 1
        ):
            raise ValueError(f"timing: period_steps must be a positive integer, got {timing.period_steps!r}")
        if dt is not None and timing.dt is not None and abs(float(dt) - timing.dt) > 1e-9 * timing.dt:
            rate = 1.0 / (timing.period_steps * timing.dt)
            raise ValueError(
                f"timing: the {rate:g} Hz controller was built for dt = {timing.dt:g} s "
                f"({timing.period_steps} steps a period), but the rollout steps dt = {float(dt):g} s, "
                f"which would make it {1.0 / (timing.period_steps * float(dt)):g} Hz; "
                f"build it with sampled(rate, {float(dt):g})"
            )
    elif timing.delay:
        raise ValueError("a delay needs a sampled controller: give a control rate")
    if isinstance(timing.delay, bool) or not isinstance(timing.delay, int) or timing.delay < 0:
        raise ValueError(f"timing: delay must be a non-negative integer of periods, got {timing.delay!r}")
    if (
        timing.period_steps is not None
        and n_steps is not None
        and timing.period_steps * (timing.delay + 1) > n_steps
    ):
        raise ValueError(
            f"the first command would arrive after the run: {timing.delay + 1} control period(s) of "
            f"{timing.period_steps} steps exceed its {n_steps} steps"
        )
    plant = system.plant.name or type(system.plant).__name__
    if system.sensors is not None and not system.plant.has_sensor_channels:
        raise ValueError(f"the {plant} has no sensor model: it takes no sensor noise, encoders or estimated "
                         "velocities")  # fmt: skip
    if not system.plant.takes_reflected_inertia and system.actuator.reflected_inertia() is not None:
        raise ValueError(f"the {plant}'s motors are torque sources: a geared DC motor is not modelled for it")
    if system.sensors is not None:
        system.sensors.validate_plant(system.plant)
        if not timing.sampled:
            raise ValueError(
                "sensor noise, encoders and velocity estimation need a sampled controller: "
                "give a control rate"
            )
        system.sensors.validate()
    if dt is not None:
        system.actuator.validate_step(dt)


def make_loop_step(system: ClosedLoop, dt):
    """A pure ``step(loop_state) -> loop_state`` for any closed loop (brax-style).

    Start from ``hoopjax.core.init_loop_state(system, x0, key)``; the state
    carries its step count, so the time is ``state.k * dt``. Unlike
    :func:`~hoopjax.core.rollout` it does not freeze failed states: check
    ``state.plant`` yourself.
    """
    validate_system(system, dt=dt)
    require_positive("dt", dt)

    def closed_loop_step(state):
        return loop_step(system, state, dt)[0]

    return closed_loop_step
