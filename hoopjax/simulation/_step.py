"""The pure, jittable step functions and the boundary checks of a closed loop."""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hoopjax._validate import describe, require_finite, require_positive
from hoopjax.control import GeometricPID, Reference, validate_gains
from hoopjax.model import PlantParams, dynamics, validate_plant, warn_if_no_equilibrium
from hoopjax.simulation._integrators import rk4_step
from hoopjax.simulation._loop import continuous_field, init_loop_state, integral_of, loop_step
from hoopjax.simulation._state import ClosedLoop, State


class StepInfo(NamedTuple):
    """Signals at the start of a step: reference position and the two torques."""

    o_ref: jnp.ndarray
    tau: jnp.ndarray
    tau_u: jnp.ndarray


def vector_field(system: ClosedLoop, state: State, t):
    """Time derivative of the 5-component ``state`` of a continuous loop, plus the signals there.

    The plant (true parameters, true incline) is driven through the actuator
    by the torque the controller computes from its nominal model (paper,
    Sections III-IV). For a loop with a sampled controller use
    :func:`make_loop_step`.
    """
    stateful_actuator = bool(jax.tree_util.tree_leaves(system.actuator.init(jnp.float32)))
    if system.timing.sampled or system.sensors is not None or stateful_actuator:
        raise ValueError(
            "vector_field covers continuous loops with exact sensors and a stateless actuator; "
            "use make_loop_step for this loop"
        )
    s = init_loop_state(system, state)
    (dx, dc, _, _), signals = continuous_field(system, (s.plant, s.controller, s.actuator, s.energy), t)
    derivative = State(*dx, integral_of(system.controller, dc))
    tau_u = dynamics.input_map(system.plant, state.theta_a) * signals.tau
    return derivative, StepInfo(o_ref=signals.o_ref, tau=signals.tau, tau_u=tau_u)


def step(system: ClosedLoop, state: State, t, dt) -> State:
    """Advance ``state`` from ``t`` to ``t + dt`` with one RK4 step (pure; jit/vmap/grad-safe)."""
    return rk4_step(lambda y, s: vector_field(system, y, s), state, t, dt)[0]


def validate_system(system: ClosedLoop, dt=None, n_steps: int | None = None) -> None:
    """Boundary checks on concrete inputs: ValueError for impossible ones, warnings otherwise.

    With ``dt`` (s), also the checks that depend on the plant step (a motor's
    electrical time constant); with ``n_steps``, that the first command arrives
    within the run.
    """
    if isinstance(system.controller, GeometricPID):  # first: a bad model is named as written
        validate_plant(system.controller.nominal, name="controller nominal plant", warn=False)
        validate_gains(system.controller.gains)
    elif not all(hasattr(system.controller, m) for m in ("init", "evaluate")):
        raise ValueError(
            "controller must implement init(x0) and evaluate(state, y, ref), "
            f"got {type(system.controller).__name__}"
        )
    validate_plant(system.plant, name="plant")
    if hasattr(system.controller, "validate"):
        system.controller.validate()
    beta = require_finite("beta", system.beta)
    if beta is not None:
        if np.any(np.abs(beta) >= np.pi / 2):
            raise ValueError(f"|beta| must be below 90 degrees, got {describe(np.degrees(beta))} degrees")
        warn_if_no_equilibrium(system.plant, beta)
    if not all(hasattr(system.actuator, m) for m in ("limit", "init", "drive", "reflected_inertia")):
        raise ValueError(
            f"actuator must implement the actuator interface, got {type(system.actuator).__name__}"
        )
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
    elif timing.delay:
        raise ValueError("a delay needs a sampled controller: give a control rate")
    if isinstance(timing.delay, bool) or not isinstance(timing.delay, int) or timing.delay < 0:
        raise ValueError(f"timing: delay must be a non-negative integer of periods, got {timing.delay!r}")
    if timing.sampled and n_steps is not None and timing.period_steps * (timing.delay + 1) > n_steps:
        raise ValueError(
            f"the first command would arrive after the run: {timing.delay + 1} control period(s) of "
            f"{timing.period_steps} steps exceed its {n_steps} steps"
        )
    if system.sensors is not None:
        if not timing.sampled:
            raise ValueError(
                "sensor noise, encoders and velocity estimation need a sampled controller: "
                "give a control rate"
            )
        system.sensors.validate()
    if dt is not None and getattr(system.actuator, "inductive", False):
        tau_e = system.actuator.electrical_time_constant()
        if float(dt) > 2.5 * tau_e:
            raise ValueError(
                f"the motor's electrical time constant L/R = {tau_e:.3g} s needs dt <= {2.5 * tau_e:.3g} s "
                f"for RK4 to be stable (got dt = {float(dt):g} s); use the quasi-static motor (inductance 0)"
            )


def make_step(plant: PlantParams, controller, reference: Reference, beta, dt):
    """A pure ``step(state, t) -> state`` for the given continuous closed loop (fixed-step RK4).

    Jit it, vmap it over states, or call ``make_step`` inside a function that
    is vmapped or differentiated with respect to gains and parameters (it
    accepts traced leaves; validation then happens where they were concrete).
    """
    system = ClosedLoop(plant=plant, controller=controller, reference=reference, beta=beta)
    validate_system(system)
    require_positive("dt", dt)

    def closed_loop_step(state: State, t) -> State:
        return step(system, state, t, dt)

    return closed_loop_step


def make_loop_step(system: ClosedLoop, dt):
    """A pure ``step(loop_state) -> loop_state`` for any closed loop (brax-style).

    Start from ``hoopjax.simulation.init_loop_state(system, x0, key)``; the state
    carries its step count, so the time is ``state.k * dt``. Unlike
    :func:`rollout` it does not freeze failed states: check
    ``state.plant`` yourself.
    """
    validate_system(system, dt=dt)
    require_positive("dt", dt)

    def closed_loop_step(state):
        return loop_step(system, state, dt)[0]

    return closed_loop_step
