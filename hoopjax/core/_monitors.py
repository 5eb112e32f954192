"""Running metrics of a rollout, as composable monitors (:class:`~hoopjax.core.AbstractMonitor`),
and the rollout status codes.

The rollout's :class:`Metrics` come from :class:`Tracking`, :class:`Speed` and
:class:`Effort`; ``rollout(..., monitors=(m1, m2))`` runs more and returns their
results in ``Metrics.extra``, so tuning can add its own terms without the core
knowing about them. Memory is independent of the number of steps.
"""

from __future__ import annotations

import enum
from typing import Any, NamedTuple

import jax.numpy as jnp

from hoopjax._pytree import pytree_dataclass
from hoopjax._small_arrays import max_of, sum_of
from hoopjax.core._monitor import AbstractMonitor, Observation


class Status(enum.IntEnum):
    """Why a rollout stopped (carried per rollout as an int32, never raised inside jit)."""

    OK = 0  #: ran to the end
    NONFINITE = 1  #: a step produced NaN or inf; frozen before it
    SPEED = 2  #: |omega_a| exceeded omega_a_limit; frozen before it
    LOST_TRACK = 3  #: the tracking error exceeded error_limit; frozen there

    @property
    def message(self) -> str:
        return _MESSAGES[self]


_MESSAGES = {
    Status.OK: "ok",
    Status.NONFINITE: "non-finite state",
    Status.SPEED: "actuator speed bound",
    Status.LOST_TRACK: "lost track (tracking error above its bound)",
}


class RolloutError(RuntimeError):
    """Raised by ``simulate(..., throw=True)`` or :func:`raise_on_failure` for a failed rollout."""


def raise_on_failure(metrics) -> None:
    """RolloutError naming the first failed rollout of ``metrics`` (a concrete batch or single)."""
    import numpy as np

    status = np.atleast_1d(np.asarray(metrics.status))
    failures = np.flatnonzero(status != Status.OK)
    if failures.size:
        i = int(failures[0])
        when = float(np.atleast_1d(np.asarray(metrics.failure_time))[i])
        where = f"rollout {i} " if status.size > 1 else "rollout "
        raise RolloutError(
            f"{where}stopped at t = {when:.6g} s: {Status(int(status[i])).message} "
            f"({failures.size} of {status.size} failed)"
        )


def nonfinite_from_the_start(status, failure_time, dt):
    """Which rollouts became non-finite in their first step: no result of theirs can mean
    anything (a parameter, gain or limit out of range for the precision); a command refuses
    a run made only of them."""
    import numpy as np

    status, failure_time = np.asarray(status), np.asarray(failure_time, float)
    return (status == Status.NONFINITE) & (failure_time <= float(dt) * (1 + 1e-6))


#: What a command says of a run that is non-finite from its first step.
NONFINITE_START_MESSAGE = (
    "the loop is not finite from its first step: a parameter, gain or limit is out of range for "
    "the precision (float32 unless --x64); nothing was written"
)


def _keep(alive, new, old):
    return jnp.where(alive, new, old)


class TrackingAcc(NamedTuple):
    sum_sq_error: Any
    sum_sq_tail_error: Any
    first_sq_error: Any
    last_violation: Any
    tail_max_abs_error: Any
    peak_position: Any
    peak_time: Any


@pytree_dataclass
class Tracking(AbstractMonitor):
    """Tracking error: ISE (trapezoid), tail ISE and max, settling time, peak.

    ``tail_start`` (s): the window over which tail metrics count;
    ``settle_band`` (m): the band of the settling time.
    """

    tail_start: Any = 0.0
    settle_band: Any = 1e-3

    def init(self, zero) -> TrackingAcc:
        return TrackingAcc(zero, zero, zero, zero - 1.0, zero, zero - jnp.inf, zero)

    def update(self, acc: TrackingAcc, obs: Observation, alive) -> TrackingAcc:
        abs_error = obs.error
        t, o = obs.t, obs.position
        tail = t >= self.tail_start
        higher = o > acc.peak_position
        sum_sq = _keep(alive, acc.sum_sq_error + abs_error**2, acc.sum_sq_error)
        return TrackingAcc(
            sum_sq_error=sum_sq,
            sum_sq_tail_error=_keep(
                alive, jnp.where(tail, acc.sum_sq_tail_error + abs_error**2, acc.sum_sq_tail_error),
                acc.sum_sq_tail_error,
            ),
            first_sq_error=jnp.where(obs.k == 0, sum_sq, acc.first_sq_error),
            last_violation=_keep(
                alive, jnp.where(abs_error > self.settle_band, t, acc.last_violation), acc.last_violation
            ),
            tail_max_abs_error=_keep(
                alive,
                jnp.where(tail, jnp.maximum(acc.tail_max_abs_error, abs_error), acc.tail_max_abs_error),
                acc.tail_max_abs_error,
            ),
            peak_position=_keep(alive, jnp.where(higher, o, acc.peak_position), acc.peak_position),
            peak_time=_keep(alive, jnp.where(higher, t, acc.peak_time), acc.peak_time),
        )  # fmt: skip

    def finish(self, acc: TrackingAcc, last: Observation, alive, dt) -> dict:
        acc = self.update(acc, last, alive)
        last_sq = last.error**2
        # Trapezoid: sum of all samples minus half of the two end samples.
        ise = dt * (acc.sum_sq_error - 0.5 * acc.first_sq_error - 0.5 * jnp.where(alive, last_sq, 0.0))
        return dict(
            ise=ise,
            tail_ise=dt * acc.sum_sq_tail_error,
            settling_time=jnp.where(
                acc.last_violation >= last.t, jnp.inf, jnp.maximum(acc.last_violation + dt, 0.0)
            ),
            final_abs_error=last.error,
            tail_max_abs_error=acc.tail_max_abs_error,
            peak_position=acc.peak_position,
            peak_time=acc.peak_time,
        )


@pytree_dataclass
class Speed(AbstractMonitor):
    """Actuator speed: max |omega_a| and dt times the sum of omega_a^2 over every sample, end included."""

    def init(self, zero):
        return (zero, zero)

    def update(self, acc, obs: Observation, alive):
        peak, total = acc
        speed = obs.speed
        return (
            _keep(alive, jnp.maximum(peak, speed), peak),
            _keep(alive, total + speed**2, total),
        )

    def finish(self, acc, last: Observation, alive, dt) -> dict:
        peak, total = self.update(acc, last, alive)
        return dict(max_abs_omega_a=peak, actuator_speed_integral=dt * total)


@pytree_dataclass
class Excursion(AbstractMonitor):
    """The peak, over every sample, of the plant's excursion toward its failure mode
    (:meth:`~hoopjax.core.AbstractPlant.excursion`, in [0, 1])."""

    def init(self, zero):
        return zero

    def update(self, acc, obs: Observation, alive):
        return _keep(alive, jnp.maximum(acc, obs.excursion), acc)

    def finish(self, acc, last: Observation, alive, dt) -> dict:
        return dict(max_excursion=self.update(acc, last, alive))


@pytree_dataclass
class Effort(AbstractMonitor):
    """Actuator effort: peak |tau| and |command|, integral of tau^2 (rectangle rule over the
    steps), peak mechanical power |tau (omega - omega_a)|; over all motors of a vector command
    (the largest |tau_i|, the sum of tau_i^2, the total power). (The supply energy is integrated
    with the plant, ``LoopState.energy``, since a rectangle rule is biased for it: the torque
    and the acceleration it causes are correlated within a step.)"""

    def init(self, zero):
        return (zero, zero, zero, zero)

    def update(self, acc, obs: Observation, alive):
        peak_tau, peak_command, sum_sq_tau, peak_power = acc
        s = obs.signals
        # Over the motors of a vector command (a scalar one: the values themselves).
        return (
            _keep(alive, jnp.maximum(peak_tau, max_of(jnp.abs(s.tau))), peak_tau),
            _keep(alive, jnp.maximum(peak_command, max_of(jnp.abs(s.command))), peak_command),
            _keep(alive, sum_sq_tau + sum_of(s.tau**2), sum_sq_tau),
            _keep(alive, jnp.maximum(peak_power, jnp.abs(sum_of(s.tau * s.joint_speed))), peak_power),
        )

    def finish(self, acc, last: Observation, alive, dt) -> dict:
        peak_tau, peak_command, sum_sq_tau, peak_power = self.update(acc, last, alive)
        end_sample = _keep(alive, sum_of(last.signals.tau**2), 0.0)  # the end sample starts no step
        return dict(
            max_abs_tau=peak_tau,
            max_abs_command=peak_command,
            effort=dt * (sum_sq_tau - end_sample),
            max_abs_power=peak_power,
        )
