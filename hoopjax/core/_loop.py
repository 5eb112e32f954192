r"""One plant step of the composed closed loop: plant, sensors, controller, actuator.

Continuous controller (``Timing.period_steps is None``, the paper's): the
controller is evaluated at every RK4 stage and its state integrated with the
plant's; sensors must be exact.

Sampled controller with period ``T_c = m dt``: at each instant ``t_k`` (every
``m``-th step) the sensors read the plant, the controller computes its
command from that measurement and advances its state by forward Euler,
``c_{k+1} = c_k + T_c \dot c_k`` (for the PID, eq. (IntegratorError)), the
actuator's limit is applied, and the command enters a delay line of ``d``
periods. The line's oldest entry is held (zero-order hold) and applied until
the next instant; before the first command arrives the actuator is commanded
zero. Between instants the plant and the actuator's own state (a motor
current) are integrated by RK4 at ``dt``. After every step the plant retracts its state onto its
configuration manifold (:meth:`~hoopjax.core.AbstractPlant.retract`; the hoop's is the identity).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from hoopjax._small_arrays import sum_of
from hoopjax.core._integrators import rk4_step
from hoopjax.core._state import ClosedLoop, LoopState


class Signals(NamedTuple):
    """The loop's signals at one instant (what monitors and trajectories record)."""

    o_ref: jnp.ndarray | None  #: m, the reference of the tracked output (None until the loop sets it)
    command: jnp.ndarray  #: N m, the (limited) torque command in effect at the actuator
    tau: jnp.ndarray  #: N m, torque the actuator applies to the joint
    power_in: jnp.ndarray | None  #: W, power the actuator draws from its supply (None: none)
    current: jnp.ndarray  #: A, motor current (0 for an ideal torque source)
    joint_speed: jnp.ndarray  #: rad/s, the plant's joint speed (hoop: w = omega - omega_a)


def plant_response(system: ClosedLoop, x, actuator_state, command):
    """(d x/dt, d actuator_state/dt, Signals without o_ref) under ``command`` (N m)."""
    w = system.plant.joint_speed(x)
    drive = system.actuator.drive(actuator_state, command, w)
    dx = system.plant.field(x, drive.tau, system.friction, system.actuator.reflected_inertia())
    signals = Signals(
        o_ref=None,
        command=command,
        tau=drive.tau,
        power_in=drive.power_in,
        current=drive.current,
        joint_speed=w,
    )
    return dx, drive.state_dot, signals


def _energy_rate(signals: Signals):
    # Integrated only for an actuator with a supply: a rectangle rule is biased (the torque and
    # the acceleration it causes are correlated within a step), and RK4 costs 8 % of a step.
    return () if signals.power_in is None else sum_of(signals.power_in)  # all motors' supply


def continuous_field(system: ClosedLoop, y, t):
    """RK4 right-hand side of the (plant, controller, actuator, supply energy) states of a
    continuous controller."""
    x, c, a, _ = y
    ref = system.reference.derivatives(t)
    command, c_dot = system.controller.evaluate(c, x, ref)
    command = system.actuator.limit(command)
    dx, a_dot, signals = plant_response(system, x, a, command)
    return (dx, c_dot, a_dot, _energy_rate(signals)), signals._replace(o_ref=ref[0])


def held_field(system: ClosedLoop, y, t, command):
    """RK4 right-hand side of the (plant, actuator, supply energy) states under a held command."""
    x, a, _ = y
    dx, a_dot, signals = plant_response(system, x, a, command)
    return (dx, a_dot, _energy_rate(signals)), signals._replace(o_ref=system.reference(t))


def controller_step(controller, actuator, state, y, ref, period):
    """``(command, next controller state)`` at one control instant: the controller's command
    from the measurement ``y`` and the reference ``ref``, limited by the actuator, and its state
    advanced over the period (:meth:`~hoopjax.core.AbstractController.discrete_update`).

    The one definition of what a sampled controller computes: the loop calls it, and
    :mod:`hoopjax.export` translates it to C.
    """
    command, state_dot = controller.evaluate(state, y, ref)
    next_state = controller.discrete_update(state, state_dot, period)
    return actuator.limit(command), next_state


def control_instant(system: ClosedLoop, s: LoopState, t, period) -> LoopState:
    """The loop state after the control instant at ``t``: new controller state, sensor
    state and delay line."""
    if system.sensors is None:
        y, sensors = s.plant, s.sensors
    else:
        key = jax.random.fold_in(s.key, s.k)
        y, sensors = system.sensors.measure(s.sensors, system.plant, s.plant, key, period)
    command, controller = controller_step(
        system.controller, system.actuator, s.controller, y, system.reference.derivatives(t), period
    )
    queue = jnp.concatenate([jnp.reshape(command, (1, *jnp.shape(command))), s.queue[:-1]])
    return s._replace(controller=controller, sensors=sensors, queue=queue)


def _step_from(system: ClosedLoop, s: LoopState, dt):
    """``(s, field, y, t)`` of the step from ``s``: the loop state after the control instant at its
    start (if one falls there), the RK4 right-hand side, the state it integrates and the time."""
    dtype = state_dtype(s.plant)
    t = s.k.astype(dtype) * dt
    m = system.timing.period_steps
    if m is None:
        field = lambda y, tt: continuous_field(system, y, tt)  # noqa: E731
        return s, field, (s.plant, s.controller, s.actuator, s.energy), t
    # A real branch, not a select: the step count is the same for every rollout of a batch,
    # so sensors, noise and controller run only at the instants (measured: 2x at 50 Hz).
    s = jax.lax.cond(s.k % m == 0, lambda s_: control_instant(system, s_, t, m * dt), lambda s_: s_, s)
    held = s.queue[-1]
    field = lambda y, tt: held_field(system, y, tt, held)  # noqa: E731
    return s, field, (s.plant, s.actuator, s.energy), t


def loop_step(system: ClosedLoop, s: LoopState, dt):
    """Advance the loop by one plant step: ``(new LoopState, Signals at the step's start)``.

    Pure and traceable (jit, vmap, grad); the time is ``s.k dt``.
    """
    s, field, y, t = _step_from(system, s, dt)
    y, signals = rk4_step(field, y, t, dt, rolled=system.plant.rolled_rk4)
    x = system.plant.retract(y[0])
    if system.timing.period_steps is None:
        _, c, a, e = y
        return s._replace(plant=x, controller=c, actuator=a, energy=e, k=s.k + 1), signals
    _, a, e = y
    return s._replace(plant=x, actuator=a, energy=e, k=s.k + 1), signals


def loop_signals(system: ClosedLoop, s: LoopState, dt) -> Signals:
    """The Signals :func:`loop_step` returns from ``s``, without taking the step (what a rollout
    records at its end: one evaluation of the loop instead of an RK4 step's four)."""
    _, field, y, t = _step_from(system, s, dt)
    return field(y, t)[1]


def state_dtype(x):
    """The floating dtype a plant state computes in (that of its first leaf)."""
    return jnp.result_type(jax.tree_util.tree_leaves(x)[0])


def init_loop_state(system: ClosedLoop, x0, key=None) -> LoopState:
    """The loop's state at t = 0 from the user's initial state ``x0`` (or a LoopState, returned
    as is; for the hoop, a :class:`~hoopjax.plants.hoop.State`).

    ``key``: PRNG key of the sensor noise (default ``jax.random.key(0)``).
    """
    if isinstance(x0, LoopState):
        return x0
    plant = system.plant.initial_state(x0)
    dtype = state_dtype(plant)
    timing = system.timing
    queue: Any
    sensors: Any
    if timing.sampled:
        queue = jnp.zeros((timing.delay + 1, *system.plant.command_shape), dtype)
        sensors = () if system.sensors is None else system.sensors.init(system.plant, plant)
    else:
        queue, sensors = (), ()
    return LoopState(
        plant=plant,
        controller=system.controller.init(x0),
        actuator=system.actuator.init(dtype, system.plant.command_shape),
        sensors=sensors,
        queue=queue,
        key=jax.random.key(0) if key is None else key,
        energy=jnp.zeros_like(system.plant.actuator_speed(plant)) if _has_supply(system, dtype) else (),
        k=jnp.zeros((), jnp.int32),
    )


def _has_supply(system: ClosedLoop, dtype) -> bool:
    """Whether the actuator reports the power it draws (its drive's ``power_in`` is not None)."""
    zero = jnp.zeros(system.plant.command_shape, dtype)
    return system.actuator.drive(system.actuator.init(dtype, zero.shape), zero, zero).power_in is not None


def reported_state(system: ClosedLoop, s: LoopState):
    """The user's view of a loop state (for the hoop, ``(o, omega, theta_a, omega_a, o_int)``),
    with the controller's integral state (zero for a controller without one)."""
    integral = system.controller.integral(s.controller)
    return system.plant.report_state(s.plant, integral)
