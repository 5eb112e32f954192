"""Closed-loop rollouts with ``lax.scan``: trajectories, running metrics, failure isolation.

A rollout advances the closed loop ``n_steps`` plant steps of size ``dt``
(:func:`hoopjax.core._loop.loop_step`). Each rollout carries a status code
instead of raising (jit-safe): when a step would produce a non-finite state,
or an actuator speed above ``omega_a_limit``, or when the tracking error exceeds
``error_limit`` (a robot that has run away down the slope), the state is frozen at
the last good value and the status records why. A frozen rollout keeps bounded angles,
so it never slows or poisons the rest of a vmapped batch, and its metrics stop
accumulating.
"""

from __future__ import annotations

import functools
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from hoopjax._pytree import cast_floats, depending_on, resolve_dtype
from hoopjax._validate import require_finite, require_memory, require_positive
from hoopjax.core._loop import init_loop_state, loop_signals, loop_step, reported_state, state_dtype
from hoopjax.core._monitor import Observation
from hoopjax.core._monitors import Effort, Excursion, Speed, Status, Tracking, raise_on_failure
from hoopjax.core._state import ClosedLoop, LoopState
from hoopjax.core._step import require_interfaces, validate_system

STATUS_OK = Status.OK
STATUS_NONFINITE = Status.NONFINITE
STATUS_SPEED = Status.SPEED
STATUS_LOST_TRACK = Status.LOST_TRACK
STATUS_NAMES = {status.value: status.message for status in Status}
#: rad/s, the default |omega_a| bound above which a rollout is frozen and flagged (the sweep's).
DEFAULT_OMEGA_A_LIMIT = 100.0
#: Step counts are int32 inside the rollout.
MAX_STEPS = 2**31 - 1
#: m, the default bound on the tracking error beyond which a rollout has lost track.
DEFAULT_ERROR_LIMIT = 10.0
#: The settling band: max(SETTLE_FRACTION |o_e(0)|, SETTLE_FLOOR) (m).
SETTLE_FRACTION = 0.02
SETTLE_FLOOR = 1e-3


class Metrics(NamedTuple):
    """Per-rollout summary, accumulated on the fly (memory independent of n_steps).

    status: a :class:`Status` code. failure_time: when |omega_a| crossed
    ``omega_a_limit`` (linear interpolation inside the failing step, so it is
    differentiable), the end of the step that went non-finite, or the sample at
    which the tracking error first exceeded ``error_limit``; inf for a rollout
    that ran to the end.
    ise: integral of o_e^2 dt (trapezoidal, m^2 s) up to the end or the failure.
    actuator_speed_integral: dt times the sum of omega_a^2 over the samples
    (rad^2/s), a smooth measure of the energy the actuator gains.
    tail_ise: dt times the sum of o_e^2 over t >= tail_start (m^2 s).
    settling_time: first time after which |o_e| stays within ``settle_band``
    (inf if it never does). tail_max_abs_error: max |o_e| over t >= tail_start (m).
    max_abs_tau: peak |torque the actuator applied| (N m); max_abs_command:
    peak |limited torque command| (N m); effort: integral of tau^2 dt
    (N^2 m^2 s); max_abs_power: peak |tau (omega - omega_a)| (W); max_excursion: the peak of
    the plant's :meth:`~hoopjax.core.AbstractPlant.excursion` (in [0, 1]); energy_in:
    energy drawn from the actuator's supply (J; None for an ideal torque source).
    extra: the results of the monitors passed to :func:`rollout`, in order.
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
    max_abs_command: jnp.ndarray | None = None
    effort: jnp.ndarray | None = None
    max_abs_power: jnp.ndarray | None = None
    max_excursion: jnp.ndarray | None = None
    energy_in: jnp.ndarray | None = None
    extra: Any = ()

    def arrays(self) -> dict:
        """The numeric metrics by name (``extra`` and absent ones left out)."""
        return {k: v for k, v in self._asdict().items() if k != "extra" and v is not None}


def summarize_run(metrics: Metrics, T: float, initial_error: float) -> dict:
    """A recorded run's figures of merit as plain floats (what ``summary.json`` files hold; the
    settling time None if never settled): ISE, RMS error over ``T``, settling time and its band
    ``max(2 % of the initial error, 1 mm)`` (``initial_error`` in m), final error, peak actuator
    speed and torque, status and its message."""
    import math

    import numpy as np

    m = jax.tree_util.tree_map(np.asarray, metrics)
    settling = float(m.settling_time)
    return {
        "ise": float(m.ise),
        "rms_error": float(np.sqrt(m.ise / T)),
        "settling_time_2pct": settling if math.isfinite(settling) else None,
        "settling_band": max(SETTLE_FRACTION * initial_error, SETTLE_FLOOR),
        "final_abs_error": float(m.final_abs_error),
        "max_abs_omega_a": float(m.max_abs_omega_a),
        "max_abs_tau": float(m.max_abs_tau),
        "status": int(m.status),
        "status_message": STATUS_NAMES[int(m.status)],
    }


class Trajectory(NamedTuple):
    """A recorded rollout: n_steps + 1 samples from t = 0 to t = n_steps dt.

    states: the plant's report of its state with the controller's integral (for the hoop,
    (o, omega, theta_a, omega_a, o_int)); o_ref (m); tau: torque applied by the actuator
    (N m, joint friction excluded); tau_u: the input it makes in the plant's equations
    (:meth:`~hoopjax.core.AbstractPlant.equation_input`; for the hoop ``input_map(plant, theta_a) tau``);
    command: the limited torque
    command in effect (N m); current (A); power_in (W); loop: the full
    :class:`LoopState` at each sample; metrics.
    """

    t: jnp.ndarray
    states: Any
    o_ref: jnp.ndarray
    tau: jnp.ndarray
    tau_u: jnp.ndarray
    metrics: Metrics
    command: jnp.ndarray | None = None
    current: jnp.ndarray | None = None
    power_in: jnp.ndarray | None = None
    loop: LoopState | None = None


def _is_healthy(system: ClosedLoop, s: LoopState, omega_a_limit):
    leaves = jax.tree_util.tree_leaves((s.plant, s.controller, s.actuator, s.sensors, s.queue, s.energy))
    finite = functools.reduce(jnp.logical_and, [jnp.all(jnp.isfinite(x)) for x in leaves])
    return finite, system.plant.actuator_speed(s.plant) <= omega_a_limit


def _observe(system: ClosedLoop, k, t, x, signals) -> Observation:
    plant = system.plant
    return Observation(
        k=k,
        t=t,
        plant=x,
        signals=signals,
        error=plant.tracking_error(x, signals.o_ref),
        position=plant.progress(x),
        speed=plant.actuator_speed(x),
        excursion=plant.excursion(x),
    )


#: s, the final window of a rollout's tail metrics when none is given (the sweep's criterion's).
DEFAULT_TAIL_WINDOW = 5.0


def rollout(
    system: ClosedLoop,
    x0,
    dt,
    n_steps: int,
    *,
    record: bool = True,
    omega_a_limit=DEFAULT_OMEGA_A_LIMIT,
    error_limit=DEFAULT_ERROR_LIMIT,
    tail_start=None,
    settle_fraction=SETTLE_FRACTION,
    settle_floor=SETTLE_FLOOR,
    unroll: int = 1,
    remat: bool = False,
    key=None,
    monitors: tuple = (),
    gradient_window: int = 0,
):
    """Run one closed-loop rollout; returns ``(Trajectory or None, Metrics)``.

    system: the :class:`ClosedLoop`. x0: the user's initial state (for the hoop a
    :class:`~hoopjax.plants.hoop.State`), or a :class:`LoopState`. dt: plant step (s).
    n_steps: number of steps (static).
    omega_a_limit: |omega_a| bound (rad/s, default 100, the sweep's; ``jnp.inf`` for
    none) above which the rollout is frozen and flagged. error_limit: the tracking-error bound
    (m, default 10; ``jnp.inf`` for none) beyond which it is frozen and flagged as
    ``Status.LOST_TRACK``. tail_start: start of the tail window (s; default the last
    :data:`DEFAULT_TAIL_WINDOW` s of the run, or all of a shorter one). The settling band is
    ``max(settle_fraction |o_e(0)|, settle_floor)`` (m). key: PRNG key of the sensor noise
    (default ``jax.random.key(0)``). monitors: extra monitors
    (:class:`~hoopjax.core.AbstractMonitor`) whose results go to ``Metrics.extra``.

    Pure and traceable: jit it with ``n_steps``, ``record`` and ``unroll``
    static, vmap it over any leaf of ``system`` or ``x0``, differentiate it.
    ``remat=True`` wraps the step in ``jax.checkpoint``, so reverse-mode
    gradients store only the carried state per step, not every intermediate.
    ``gradient_window=W > 0`` (static) cuts the state's sensitivity every W steps: the
    loop's floating-point state passes through ``lax.stop_gradient`` at steps W, 2W, ...,
    so a derivative of the metrics sums, over windows, the sensitivity of each window's
    contributions to the state it started from, treated as given (truncated sensitivity:
    bounded where the loop is chaotic). Values are unchanged.
    """
    if isinstance(n_steps, bool) or not isinstance(n_steps, int) or not 1 <= n_steps <= MAX_STEPS:
        raise ValueError(f"n_steps must be a whole number of steps in [1, {MAX_STEPS}], got {n_steps!r}")
    require_positive("dt", dt)  # concrete values only: a traced dt is checked where it was made
    require_interfaces(system)
    if isinstance(gradient_window, bool) or not isinstance(gradient_window, int) or gradient_window < 0:
        raise ValueError(
            f"gradient_window must be a non-negative whole number of steps, got {gradient_window!r}"
        )
    s0 = init_loop_state(system, x0, key)
    dtype = state_dtype(s0.plant)
    dt = jnp.asarray(dt, dtype)
    o_e0 = system.plant.tracking_error(s0.plant, system.reference(jnp.zeros((), dtype)))
    if tail_start is None:
        tail_start = jnp.maximum(n_steps * dt - DEFAULT_TAIL_WINDOW, 0.0)
    tracking = Tracking(tail_start=tail_start, settle_band=jnp.maximum(settle_fraction * o_e0, settle_floor))
    core_monitors = (tracking, Speed(), Effort(), Excursion())
    all_monitors = (*core_monitors, *monitors)
    zero = jnp.zeros_like(system.plant.actuator_speed(s0.plant))
    acc0 = tuple(m.init(zero) for m in all_monitors)
    status0 = jnp.zeros(jnp.shape(zero), jnp.int32)

    # The step index is carried, not scanned over: an arange of n_steps would hold 4 bytes a
    # step in memory (8 GiB at 2^31 steps).
    def body(carry, _):
        s, acc, status, failure_time, k = carry
        s = s._replace(k=k)
        if gradient_window:
            s = _cut_sensitivity(s, (k > 0) & (k % gradient_window == 0))
        t = k.astype(dtype) * dt
        candidate, signals = loop_step(system, s, dt)
        alive = status == STATUS_OK
        obs = _observe(system, k, t, s.plant, signals)
        acc = tuple(m.update(a, obs, alive) for m, a in zip(all_monitors, acc, strict=True))
        finite, bounded = _is_healthy(system, candidate, omega_a_limit)
        lost_now = alive & (obs.error > error_limit)  # at the step's start: the step is not taken
        failed_now = alive & ~lost_now & ~(finite & bounded)
        code = jnp.where(finite, STATUS_SPEED, STATUS_NONFINITE).astype(jnp.int32)
        # Where |omega_a| crosses the bound, by linear interpolation inside the step:
        # differentiable in the gains, so tuning sees a divergence come earlier or later.
        speed_before = obs.speed
        speed_after = jnp.where(finite, system.plant.actuator_speed(candidate.plant), 0.0)
        rise = jnp.where(finite & ~bounded, speed_after - speed_before, 1.0)
        fraction = jnp.clip((omega_a_limit - speed_before) / jnp.maximum(rise, 1e-30), 0.0, 1.0)
        crossing = t + jnp.where(finite & ~bounded, fraction, 1.0) * dt
        status = jnp.where(failed_now, code, jnp.where(lost_now, STATUS_LOST_TRACK, status))
        failure_time = jnp.where(failed_now, crossing, jnp.where(lost_now, t, failure_time))
        advance = alive & ~failed_now & ~lost_now
        next_state = jax.tree_util.tree_map(lambda new, old: jnp.where(advance, new, old), candidate, s)
        return (next_state, acc, status, failure_time, k + 1), ((s, signals) if record else None)

    if remat:
        body = jax.checkpoint(body)
    # Dependent on the system from the start: scan's rules trace the body once, not until its
    # carry's batching and derivatives settle.
    carry0 = depending_on((s0, acc0, status0, zero + jnp.inf, jnp.zeros((), jnp.int32)), (system, s0))
    (final, acc, status, failure_time, _), recorded = jax.lax.scan(
        body, carry0, None, length=n_steps, unroll=unroll
    )
    final = final._replace(k=jnp.asarray(n_steps, jnp.int32))
    t_end = jnp.asarray(n_steps, dtype) * dt
    signals_end = loop_signals(system, final, dt)
    alive = status == STATUS_OK
    last = _observe(system, final.k, t_end, final.plant, signals_end)
    results = [m.finish(a, last, alive, dt) for m, a in zip(all_monitors, acc, strict=True)]
    named = {}
    for r in results[: len(core_monitors)]:
        named.update(r)
    metrics = Metrics(
        status=status,
        failure_time=failure_time,
        energy_in=None if isinstance(final.energy, tuple) else final.energy,
        extra=tuple(results[len(core_monitors) :]),
        **named,
    )
    if not record:
        return None, metrics
    loops, signals = recorded
    append = lambda seq, last_: jnp.concatenate([seq, jnp.asarray(last_)[None]])  # noqa: E731
    loops = jax.tree_util.tree_map(append, loops, final)
    signals = jax.tree_util.tree_map(append, signals, signals_end)
    trajectory = Trajectory(
        t=jnp.arange(n_steps + 1, dtype=dtype) * dt,
        states=reported_state(system, loops),
        o_ref=signals.o_ref,
        tau=signals.tau,
        tau_u=system.plant.equation_input(loops.plant, signals.tau),
        metrics=metrics,
        command=signals.command,
        current=signals.current,
        power_in=signals.power_in,
        loop=loops,
    )
    return trajectory, metrics


def _cut_sensitivity(s: LoopState, cut) -> LoopState:
    """``s`` with no derivative in its floating-point leaves where ``cut`` (values unchanged)."""

    def leaf(x):
        if not jnp.issubdtype(jnp.result_type(x), jnp.inexact):
            return x  # step counts and PRNG keys carry no derivative
        return jnp.where(cut, jax.lax.stop_gradient(x), x)

    return jax.tree_util.tree_map(leaf, s)


_rollout_jit = jax.jit(
    rollout, static_argnames=("n_steps", "record", "unroll", "remat", "monitors", "gradient_window")
)


def num_steps(T, dt) -> int:
    """round(T / dt), after checking both are positive and finite, and that the rollout's
    int32 step counter can hold it. A T that is not a whole number of steps warns (to 1e-9)."""
    import warnings

    require_positive("T", T)
    require_positive("dt", dt)
    ratio = float(T) / float(dt)
    if not ratio < MAX_STEPS:
        raise ValueError(f"T / dt = {ratio:.3g} steps is more than a rollout can count ({MAX_STEPS})")
    n = round(ratio)
    if n < 1:
        raise ValueError(f"T = {T:g} s is shorter than one step of dt = {dt:g} s")
    if abs(ratio - n) > 1e-9 * max(1.0, ratio):
        warnings.warn(
            f"T = {T:g} s is not a whole number of steps of dt = {dt:g} s: running {n} steps, "
            f"T = {n * float(dt):g} s",
            UserWarning,
            stacklevel=2,
        )
    return n


def _require_memory_for_record(n_steps: int, dtype, delay: int) -> None:
    """A recorded trajectory keeps every sample: refuse one larger than half the machine's memory."""
    values_per_sample = 24 + delay  # the loop state, the signals and the delay line, with room
    need = (n_steps + 1) * values_per_sample * jnp.dtype(dtype).itemsize
    require_memory(
        need, f"recording {n_steps} steps", "shorten T or lengthen dt (a sweep keeps no trajectory)"
    )


def _batched_leaves_message(system, x0) -> str:
    """Why one step changed the state's shapes: leaves with an axis that simulate does not
    batch (a batch of systems needs jax.vmap, or a sweep)."""
    arrays = [
        f"{label}{jax.tree_util.keystr(path)} {tuple(jnp.shape(leaf))}"
        for tree, label in ((system, "system"), (x0, "x0"))
        for path, leaf in jax.tree_util.tree_leaves_with_path(tree)
        if jnp.ndim(leaf) > 0
    ]
    return (
        "simulate runs one system, but one step changes the state's shape: the array leaves "
        f"{', '.join(arrays[:4]) or '(none)'} need jax.vmap over simulate's rollout, or a sweep"
    )


def simulate(
    system: ClosedLoop,
    x0,
    *,
    T: float,
    dt: float,
    dtype=None,
    omega_a_limit=DEFAULT_OMEGA_A_LIMIT,
    error_limit=DEFAULT_ERROR_LIMIT,
    tail_window: float = DEFAULT_TAIL_WINDOW,
    seed: int = 0,
    throw: bool = False,
) -> Trajectory:
    """Simulate the closed loop ``system`` from the user's initial state ``x0`` for ``T`` seconds
    (RK4, step ``dt`` in s), recording every sample.

    ``seed``: the sensor-noise seed. ``omega_a_limit`` (rad/s): freeze and flag the rollout
    above it; ``error_limit`` (m): likewise for the tracking error (``Status.LOST_TRACK``).
    ``tail_window`` (s): the final window of the tail metrics. ``throw=True``
    raises :class:`RolloutError` if the rollout failed instead of returning it flagged.

    float32 by default; ``dtype=jnp.float64`` after enabling x64. Validates its
    inputs (ValueError) and compiles once per static configuration: a second
    call with other gains, parameters, incline, limits or initial state reuses it.
    """
    dtype = resolve_dtype(dtype)
    n_steps = num_steps(T, dt)
    for name, bound in (("omega_a_limit", omega_a_limit), ("error_limit", error_limit)):
        if not float(bound) > 0:
            raise ValueError(f"{name} must be positive (inf for no bound), got {bound!r}")
    validate_system(system, dt=dt, n_steps=n_steps)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise ValueError(f"seed must be an integer in [0, 2^63), got {seed!r}")
    _require_memory_for_record(n_steps, dtype, system.timing.delay)
    for path, leaf in jax.tree_util.tree_leaves_with_path(x0):
        require_finite(f"x0{jax.tree_util.keystr(path)}", leaf)
    if not isinstance(x0, LoopState):  # the plant's own checks, on concrete values (a unit quaternion)
        system.plant.initial_state(x0)
    system = cast_floats(system, dtype)
    x0 = cast_floats(x0, dtype)
    try:
        trajectory, _ = _rollout_jit(
            system,
            x0,
            jnp.asarray(dt, dtype),
            n_steps,
            record=True,
            omega_a_limit=jnp.asarray(omega_a_limit, dtype),
            error_limit=jnp.asarray(error_limit, dtype),
            tail_start=jnp.asarray(n_steps * dt - tail_window, dtype),
            key=jax.random.key(seed),
        )
    except TypeError as exc:
        if "carry input and carry output" not in str(exc):
            raise
        raise ValueError(_batched_leaves_message(system, x0)) from None
    if throw:
        raise_on_failure(trajectory.metrics)
    return trajectory
