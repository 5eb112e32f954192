"""Closed-loop rollouts with ``lax.scan``: trajectories, running metrics, failure isolation.

A rollout advances the closed loop ``n_steps`` RK4 steps of size ``dt``. Each
rollout carries a status code instead of raising (jit-safe): when a step
would produce a non-finite state, or an actuator speed above
``omega_a_limit``, the state is frozen at the last good value and the status
records why. A frozen rollout keeps bounded angles, so it never slows or
poisons the rest of a vmapped batch, and its metrics stop accumulating.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp

from hoopjax._pytree import cast_floats, resolve_dtype
from hoopjax._validate import require_positive
from hoopjax.control.pid import Controller
from hoopjax.control.references import Reference
from hoopjax.model.params import PlantParams
from hoopjax.simulation.integrators import rk4_step
from hoopjax.simulation.state import PAPER_INITIAL_STATE, ClosedLoop, State, as_state
from hoopjax.simulation.step import StepInfo, validate_system, vector_field

STATUS_OK = 0  #: ran to the end
STATUS_NONFINITE = 1  #: a step produced NaN or inf; frozen before it
STATUS_SPEED = 2  #: |omega_a| exceeded omega_a_limit; frozen before it
STATUS_NAMES = {STATUS_OK: "ok", STATUS_NONFINITE: "non-finite state", STATUS_SPEED: "actuator speed bound"}


class Metrics(NamedTuple):
    """Per-rollout summary, accumulated on the fly (memory independent of n_steps).

    ise: integral of o_e^2 dt (trapezoidal, m^2 s) up to the end or the failure.
    actuator_speed_integral: integral of omega_a^2 dt (rectangle rule, rad^2/s), a
    smooth measure of the energy the actuator gains (used by gain tuning).
    tail_ise: integral of o_e^2 dt over t >= tail_start (rectangle rule).
    settling_time: first time after which |o_e| stays within ``settle_band``
    (inf if it never does). tail_max_abs_error: max |o_e| over t >= tail_start.
    failure_time: when |omega_a| crossed ``omega_a_limit`` (linear interpolation inside
    the failing step, so it is differentiable), or the end of the step that went
    non-finite; inf for a rollout that ran to the end.
    """

    status: jnp.ndarray
    failure_time: jnp.ndarray
    ise: jnp.ndarray
    actuator_speed_integral: jnp.ndarray
    tail_ise: jnp.ndarray
    settling_time: jnp.ndarray
    final_abs_error: jnp.ndarray
    tail_max_abs_error: jnp.ndarray
    max_abs_omega_a: jnp.ndarray
    max_abs_tau: jnp.ndarray
    peak_position: jnp.ndarray
    peak_time: jnp.ndarray


class Trajectory(NamedTuple):
    """A recorded rollout: n_steps + 1 samples from t = 0 to t = n_steps dt."""

    t: jnp.ndarray
    states: State
    o_ref: jnp.ndarray
    tau: jnp.ndarray
    tau_u: jnp.ndarray
    metrics: Metrics


class _Monitor(NamedTuple):
    status: jnp.ndarray
    failure_time: jnp.ndarray
    sum_sq_error: jnp.ndarray
    sum_sq_omega_a: jnp.ndarray
    sum_sq_tail_error: jnp.ndarray
    first_sq_error: jnp.ndarray
    last_violation: jnp.ndarray
    tail_max_abs_error: jnp.ndarray
    max_abs_omega_a: jnp.ndarray
    max_abs_tau: jnp.ndarray
    peak_position: jnp.ndarray
    peak_time: jnp.ndarray


def _observe(mon: _Monitor, state: State, info: StepInfo, t, tail_start, settle_band, alive) -> _Monitor:
    """Fold the sample at time ``t`` into the running metrics (only while ``alive``)."""
    abs_error = jnp.abs(state.o - info.o_ref)
    keep = lambda new, old: jnp.where(alive, new, old)  # noqa: E731
    higher = state.o > mon.peak_position
    return mon._replace(
        sum_sq_error=keep(mon.sum_sq_error + abs_error**2, mon.sum_sq_error),
        sum_sq_omega_a=keep(mon.sum_sq_omega_a + state.omega_a**2, mon.sum_sq_omega_a),
        sum_sq_tail_error=keep(
            jnp.where(t >= tail_start, mon.sum_sq_tail_error + abs_error**2, mon.sum_sq_tail_error),
            mon.sum_sq_tail_error,
        ),
        last_violation=keep(jnp.where(abs_error > settle_band, t, mon.last_violation), mon.last_violation),
        tail_max_abs_error=keep(
            jnp.where(
                t >= tail_start, jnp.maximum(mon.tail_max_abs_error, abs_error), mon.tail_max_abs_error
            ),
            mon.tail_max_abs_error,
        ),
        max_abs_omega_a=keep(jnp.maximum(mon.max_abs_omega_a, jnp.abs(state.omega_a)), mon.max_abs_omega_a),
        max_abs_tau=keep(jnp.maximum(mon.max_abs_tau, jnp.abs(info.tau)), mon.max_abs_tau),
        peak_position=keep(jnp.where(higher, state.o, mon.peak_position), mon.peak_position),
        peak_time=keep(jnp.where(higher, t, mon.peak_time), mon.peak_time),
    )


def _is_healthy(state: State, omega_a_limit):
    finite = functools.reduce(jnp.logical_and, [jnp.isfinite(x) for x in state])
    return finite, jnp.abs(state.omega_a) <= omega_a_limit


def rollout(
    system: ClosedLoop,
    x0: State,
    dt,
    n_steps: int,
    *,
    record: bool = True,
    omega_a_limit=jnp.inf,
    tail_start=0.0,
    settle_fraction=0.02,
    settle_floor=1e-3,
    unroll: int = 1,
    remat: bool = False,
):
    """Run one closed-loop rollout; returns ``(Trajectory or None, Metrics)``.

    Pure and traceable: jit it with ``n_steps``, ``record`` and ``unroll``
    static, vmap it over any leaf of ``system`` or ``x0``, differentiate it.
    The settling band is ``max(settle_fraction |o_e(0)|, settle_floor)``.
    ``remat=True`` wraps the step in ``jax.checkpoint``, so reverse-mode
    gradients store only the carried state per step, not every intermediate.
    """
    dtype = jnp.result_type(x0.o)
    dt = jnp.asarray(dt, dtype)
    field = lambda y, s: vector_field(system, y, s)  # noqa: E731
    o_e0 = jnp.abs(x0.o - system.reference(jnp.zeros((), dtype)))
    settle_band = jnp.maximum(settle_fraction * o_e0, settle_floor)
    zero = jnp.zeros_like(x0.o)
    mon0 = _Monitor(
        status=jnp.zeros(jnp.shape(x0.o), jnp.int32),
        failure_time=zero + jnp.inf,
        sum_sq_error=zero,
        sum_sq_omega_a=zero,
        sum_sq_tail_error=zero,
        first_sq_error=zero,
        last_violation=zero - 1.0,
        tail_max_abs_error=zero,
        max_abs_omega_a=zero,
        max_abs_tau=zero,
        peak_position=zero - jnp.inf,
        peak_time=zero,
    )

    def body(carry, k):
        state, mon = carry
        t = k.astype(dtype) * dt
        candidate, info = rk4_step(field, state, t, dt)
        alive = mon.status == STATUS_OK
        mon = _observe(mon, state, info, t, tail_start, settle_band, alive)
        mon = mon._replace(first_sq_error=jnp.where(k == 0, mon.sum_sq_error, mon.first_sq_error))
        finite, bounded = _is_healthy(candidate, omega_a_limit)
        failed_now = alive & ~(finite & bounded)
        code = jnp.where(finite, STATUS_SPEED, STATUS_NONFINITE).astype(jnp.int32)
        # Where |omega_a| crosses the bound, by linear interpolation inside the step:
        # differentiable in the gains, so tuning sees a divergence come earlier or later.
        speed_before = jnp.abs(state.omega_a)
        speed_after = jnp.abs(jnp.where(finite, candidate.omega_a, 0.0))
        rise = jnp.where(finite & ~bounded, speed_after - speed_before, 1.0)
        fraction = jnp.clip((omega_a_limit - speed_before) / jnp.maximum(rise, 1e-30), 0.0, 1.0)
        crossing = t + jnp.where(finite & ~bounded, fraction, 1.0) * dt
        mon = mon._replace(
            status=jnp.where(failed_now, code, mon.status),
            failure_time=jnp.where(failed_now, crossing, mon.failure_time),
        )
        advance = alive & ~failed_now
        next_state = jax.tree_util.tree_map(lambda new, old: jnp.where(advance, new, old), candidate, state)
        return (next_state, mon), ((state, info) if record else None)

    if remat:
        body = jax.checkpoint(body)
    (final, mon), recorded = jax.lax.scan(body, (x0, mon0), jnp.arange(n_steps), unroll=unroll)
    t_end = jnp.asarray(n_steps, dtype) * dt
    _, info_end = field(final, t_end)
    alive = mon.status == STATUS_OK
    mon = _observe(mon, final, info_end, t_end, tail_start, settle_band, alive)
    last_sq = (final.o - info_end.o_ref) ** 2
    # Trapezoid: sum of all samples minus half of the two end samples.
    ise = dt * (mon.sum_sq_error - 0.5 * mon.first_sq_error - 0.5 * jnp.where(alive, last_sq, 0.0))
    metrics = Metrics(
        status=mon.status,
        failure_time=mon.failure_time,
        ise=ise,
        actuator_speed_integral=dt * mon.sum_sq_omega_a,
        tail_ise=dt * mon.sum_sq_tail_error,
        settling_time=jnp.where(
            mon.last_violation >= t_end, jnp.inf, jnp.maximum(mon.last_violation + dt, 0.0)
        ),
        final_abs_error=jnp.abs(final.o - info_end.o_ref),
        tail_max_abs_error=mon.tail_max_abs_error,
        max_abs_omega_a=mon.max_abs_omega_a,
        max_abs_tau=mon.max_abs_tau,
        peak_position=mon.peak_position,
        peak_time=mon.peak_time,
    )
    if not record:
        return None, metrics
    states, infos = recorded
    append = lambda seq, last: jnp.concatenate([seq, last[None]])  # noqa: E731
    trajectory = Trajectory(
        t=jnp.arange(n_steps + 1, dtype=dtype) * dt,
        states=jax.tree_util.tree_map(append, states, final),
        o_ref=append(infos.o_ref, info_end.o_ref),
        tau=append(infos.tau, info_end.tau),
        tau_u=append(infos.tau_u, info_end.tau_u),
        metrics=metrics,
    )
    return trajectory, metrics


_rollout_jit = jax.jit(rollout, static_argnames=("n_steps", "record", "unroll", "remat"))


def num_steps(T, dt) -> int:
    """round(T / dt), after checking both are positive and finite."""
    require_positive("T", T)
    require_positive("dt", dt)
    n = round(float(T) / float(dt))
    if n < 1:
        raise ValueError(f"T = {T:g} s is shorter than one step of dt = {dt:g} s")
    return n


def simulate(
    plant: PlantParams,
    controller: Controller,
    reference: Reference,
    beta=0.0,
    x0=PAPER_INITIAL_STATE,
    *,
    T: float = 30.0,
    dt: float = 1e-3,
    dtype=None,
    omega_a_limit=jnp.inf,
    tail_window: float = 5.0,
) -> Trajectory:
    """Simulate the closed loop from ``x0`` for ``T`` seconds (RK4, step ``dt``).

    float32 by default; ``dtype=jnp.float64`` after enabling x64. Validates its
    inputs (ValueError) and compiles once per static configuration: a second
    call with other gains, parameters, incline or initial state reuses it.
    """
    dtype = resolve_dtype(dtype)
    system = ClosedLoop(plant=plant, controller=controller, reference=reference, beta=beta)
    validate_system(system)
    n_steps = num_steps(T, dt)
    system = cast_floats(system, dtype)
    x0 = as_state(x0, dtype)
    trajectory, _ = _rollout_jit(
        system,
        x0,
        jnp.asarray(dt, dtype),
        n_steps,
        record=True,
        omega_a_limit=jnp.asarray(omega_a_limit, dtype),
        tail_start=jnp.asarray(n_steps * dt - tail_window, dtype),
    )
    return trajectory
