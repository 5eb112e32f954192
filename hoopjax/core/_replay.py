r"""Open-loop replay of logged commands: a controller that holds each command until the next.

With log rows ``(t_i, u_i)``, ``t_0 < t_1 < ...``, the zero-order hold is

.. math:: u(t) = u_i \quad (t_i \le t < t_{i+1}), \qquad u(t) = 0 \ (t < t_0), \qquad
          u(t) = u_{n-1} \ (t \ge t_{n-1}).

The controller's own state is the elapsed time (``d/dt = 1``); what it measures is ignored. Run
it as a sampled controller evaluated at every plant step (``sampled(1 / dt, dt)``, what
``hoopjax simulate --commands`` does): each step then holds the command in effect at its start,
and a row that falls within ``half_step`` after a step's start counts from that step, so that
rows on the step grid switch exactly there despite the rounding of the accumulated time.
"""

from __future__ import annotations

from typing import Any

import jax.numpy as jnp
import numpy as np

from hoopjax._pytree import is_concrete, pytree_dataclass
from hoopjax.core._controller import AbstractController


@pytree_dataclass
class CommandReplay(AbstractController):
    """``times`` (s, strictly increasing, shape ``(n,)``) and ``commands`` (the plant's command
    shape after the leading ``n``: N m for a torque command); ``half_step`` (s): the tolerance
    above (half the plant step)."""

    law = "replay"
    times: Any
    commands: Any
    half_step: Any = 0.0

    def init(self, x0):
        return jnp.zeros((), jnp.result_type(self.times))

    def evaluate(self, state, y, ref):
        del y, ref
        i = jnp.searchsorted(self.times, state + self.half_step, side="right") - 1
        command = jnp.asarray(self.commands)[jnp.clip(i, 0, None)]
        return jnp.where(i >= 0, command, jnp.zeros_like(command)), jnp.ones_like(state)

    def validate(self, name: str = "controller") -> None:
        if not is_concrete(self):
            return
        t, u = np.asarray(self.times), np.asarray(self.commands)
        if t.ndim != 1 or t.shape[0] < 1 or u.shape[:1] != t.shape:
            raise ValueError(
                f"{name}: times must be 1-D and commands one row per time, got {t.shape} and {u.shape}"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(u))):
            raise ValueError(f"{name}: times and commands must be finite")
        if np.any(np.diff(t) <= 0):
            raise ValueError(f"{name}: times must be strictly increasing")


def held_response(system, x, commands, durations, substeps: int):
    r"""The plant's states at the ends of consecutive intervals, each under its own held command.

    From the plant state ``x`` (the plant's own pytree; the actuator starts from its
    ``init``: no motor current), interval ``i`` of length ``durations[i]`` (s) is integrated by
    ``substeps`` RK4 steps of ``durations[i] / substeps`` under ``commands[i]`` (the plant's
    command shape after the leading axis), through the system's actuator and friction
    (:func:`hoopjax.core._loop.held_field`, the same right-hand side as a sampled loop between
    its instants). Returns the stacked plant states, one per interval. It is what a rollout
    of :class:`CommandReplay` computes when the log's rows lie on the step grid (tested), without
    the controller, monitors and freezing: the identification's prediction of a log segment.
    """
    import jax

    from hoopjax.core._integrators import rk4_step
    from hoopjax.core._loop import _has_supply, held_field, state_dtype

    dtype = state_dtype(x)
    actuator = system.actuator.init(dtype, system.plant.command_shape)
    energy = jnp.zeros((), dtype) if _has_supply(system, dtype) else ()

    def interval(y, inputs):
        command, duration = inputs
        h = duration / substeps

        def step(state, _):
            y_, t = state
            field = lambda yy, tt: held_field(system, yy, tt, command)  # noqa: E731
            y_, _ = rk4_step(field, y_, t, h, rolled=system.plant.rolled_rk4)
            y_ = (system.plant.retract(y_[0]), *y_[1:])  # as the loop does after every step
            return (y_, t + h), None

        (y, _), _ = jax.lax.scan(step, (y, jnp.zeros((), dtype)), None, length=substeps)
        return y, y[0]

    _, states = jax.lax.scan(interval, (x, actuator, energy), (jnp.asarray(commands, dtype), durations))
    return states


@pytree_dataclass
class Dithered(AbstractController):
    r"""``controller``'s command plus a known excitation ``dither`` held from its rows (a
    :class:`CommandReplay` of the dither alone): :math:`u = u_{controller} + d(t)`.

    A closed loop excites a plant only as much as its reference and disturbances do; a dither
    added to the command, small and known, makes the log informative about more parameters (the
    log records the command sent, dither included). Its rows on the control instants, and
    ``dither.half_step`` half the control period, make each instant hold its own row. The state
    is the pair (the controller's, the elapsed time); the integral reported is the controller's.
    """

    controller: AbstractController
    dither: CommandReplay

    def init(self, x0):
        return (self.controller.init(x0), self.dither.init(x0))

    def evaluate(self, state, y, ref):
        inner, elapsed = state
        command, inner_dot = self.controller.evaluate(inner, y, ref)
        excitation, elapsed_dot = self.dither.evaluate(elapsed, y, ref)
        return command + excitation, (inner_dot, elapsed_dot)

    def discrete_update(self, state, state_dot, period):
        return (
            self.controller.discrete_update(state[0], state_dot[0], period),
            self.dither.discrete_update(state[1], state_dot[1], period),
        )

    def integral(self, state):
        return self.controller.integral(state[0])

    def validate(self, name: str = "controller") -> None:
        self.controller.validate(f"{name}.controller")
        self.dither.validate(f"{name}.dither")
