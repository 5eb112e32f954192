"""The hoop's own entry points: the paper's closed loop from plant parameters and an incline.

They build a :class:`~hoopjax.core.ClosedLoop` of a :class:`Hoop` and call the core;
``simulate`` and ``make_step`` take the true :class:`PlantParams` and the incline
``beta`` (rad) as the paper states the problem.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from hoopjax._pytree import resolve_dtype
from hoopjax._validate import require_positive
from hoopjax.core import (
    DEFAULT_ERROR_LIMIT,
    DEFAULT_OMEGA_A_LIMIT,
    DEFAULT_TAIL_WINDOW,
    ClosedLoop,
    Hardware,
    Reference,
    Trajectory,
    init_loop_state,
    rk4_step,
    validate_system,
)
from hoopjax.core import simulate as simulate_loop
from hoopjax.core._loop import continuous_field
from hoopjax.plants.hoop._params import PlantParams
from hoopjax.plants.hoop._plant import PAPER_INITIAL_STATE, Hoop, State, as_state


def closed_loop(plant: PlantParams, controller, reference: Reference, beta=0.0, hardware=None) -> ClosedLoop:
    """The closed loop of the true ``plant`` on the incline ``beta`` (rad) under ``controller``."""
    if not isinstance(plant, PlantParams):
        raise ValueError(f"plant must be hoopjax.PlantParams, got {type(plant).__name__}")
    system = ClosedLoop(plant=Hoop(params=plant, beta=beta), controller=controller, reference=reference)
    return system if hardware is None else system.with_hardware(hardware)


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
    :func:`~hoopjax.core.make_loop_step`.
    """
    stateful_actuator = bool(jax.tree_util.tree_leaves(system.actuator.init(jnp.float32)))
    if system.timing.sampled or system.sensors is not None or stateful_actuator:
        raise ValueError(
            "vector_field covers continuous loops with exact sensors and a stateless actuator; "
            "use make_loop_step for this loop"
        )
    s = init_loop_state(system, state)
    (dx, dc, _, _), signals = continuous_field(system, (s.plant, s.controller, s.actuator, s.energy), t)
    derivative = State(*dx, system.controller.integral(dc))
    tau_u = system.plant.equation_input(s.plant, signals.tau)
    return derivative, StepInfo(o_ref=signals.o_ref, tau=signals.tau, tau_u=tau_u)


def step(system: ClosedLoop, state: State, t, dt) -> State:
    """Advance ``state`` from ``t`` to ``t + dt`` with one RK4 step (pure; jit/vmap/grad-safe)."""
    return rk4_step(lambda y, s: vector_field(system, y, s), state, t, dt)[0]


def make_step(plant: PlantParams, controller, reference: Reference, beta, dt):
    """A pure ``step(state, t) -> state`` for the given continuous closed loop (fixed-step RK4).

    Jit it, vmap it over states, or call ``make_step`` inside a function that
    is vmapped or differentiated with respect to gains and parameters (it
    accepts traced leaves; validation then happens where they were concrete).
    """
    system = closed_loop(plant, controller, reference, beta)
    validate_system(system)
    require_positive("dt", dt)

    def closed_loop_step(state: State, t) -> State:
        return step(system, state, t, dt)

    return closed_loop_step


def simulate(
    plant,
    controller=None,
    reference=None,
    beta=0.0,
    x0=PAPER_INITIAL_STATE,
    *,
    T: float = 30.0,
    dt: float = 1e-3,
    dtype=None,
    omega_a_limit=DEFAULT_OMEGA_A_LIMIT,
    error_limit=DEFAULT_ERROR_LIMIT,
    tail_window: float = DEFAULT_TAIL_WINDOW,
    hardware: Hardware | None = None,
    seed: int = 0,
    throw: bool = False,
) -> Trajectory:
    """Simulate the closed loop from ``x0`` for ``T`` seconds (RK4, step ``dt`` in s).

    ``plant`` is the true :class:`PlantParams` (with ``controller``,
    ``reference`` and the incline ``beta`` in rad), or a whole
    :class:`~hoopjax.core.ClosedLoop` (then ``controller``, ``reference``, ``beta`` are
    not given). ``hardware``: the actuator, sensors, friction and timing (default: the
    paper's ideal loop). ``seed``: the sensor-noise seed. ``omega_a_limit`` (rad/s):
    freeze and flag the rollout above it; ``error_limit`` (m): likewise for the tracking
    error (``Status.LOST_TRACK``). ``throw=True`` raises
    :class:`~hoopjax.core.RolloutError` if the rollout failed instead of returning it flagged.

    float32 by default; ``dtype=jnp.float64`` after enabling x64. Validates its
    inputs (ValueError) and compiles once per static configuration: a second
    call with other gains, parameters, incline, limits or initial state reuses it.
    """
    dtype = resolve_dtype(dtype)
    if isinstance(plant, ClosedLoop):
        if controller is not None or reference is not None:
            raise ValueError(
                "simulate(system, ...) takes a ClosedLoop alone, not a controller or reference too"
            )
        system = plant
    else:
        if controller is None or reference is None:
            raise ValueError("simulate needs a controller and a reference (or a ClosedLoop)")
        system = closed_loop(plant, controller, reference, beta)
    if hardware is not None:
        system = system.with_hardware(hardware)
    return simulate_loop(
        system,
        as_state(x0, dtype),
        T=T,
        dt=dt,
        dtype=dtype,
        omega_a_limit=omega_a_limit,
        error_limit=error_limit,
        tail_window=tail_window,
        seed=seed,
        throw=throw,
    )
