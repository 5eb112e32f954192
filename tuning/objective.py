r"""The tuning objective: a smooth tracking cost over a fixed batch of uncertain plants.

For rollout i (a plant and incline from the sweep's distribution) with gains k:

.. math:: J_i(k) = \min(\mathrm{ISE}_i, c) + \lambda \int_0^T \omega_a^2\,dt
          + w_s\,\mathrm{softplus}\Big(\frac{\max_t|\omega_a| - 40}{5}\Big)
          + w\,S\tanh\!\Big(\frac{1}{S}\,\frac{\int_{T-5}^T o_e^2\,dt}{\epsilon^2 \cdot 5\,\mathrm{s}}\Big)

          + w_e \int_0^T \tau^2\,dt + w_\tau \max_t|\tau|

(the speed barrier grows as the actuator's peak speed nears the 100 rad/s
bound; the last term, the tail error relative to the 1 cm success tolerance,
saturating at ``S = 20``, rewards settling inside the success band; by
default ``lambda = 0``: the speed integral is dominated by the persistent
actuator swing of surviving rollouts and measured to steer tuning toward
*more* divergence, see docs/tuning.md)

and a rollout that diverged (frozen at the speed bound or at a non-finite
state) costs the largest value a survivor could reach, ``c + lambda
omega_max^2 T + w_s softplus(12) + w S`` plus its own effort and peak-torque
terms, plus ``w_f (1 - t_f / T)`` with
``t_f`` the time the speed bound was crossed (interpolated inside the step,
so differentiable in the gains): freezing early never looks cheaper than
surviving, and a diverged rollout's gradient asks for a later divergence
(without that term the gradient is blind to the third of the box that
diverges; with it the default run's held-out success rose from 0.519 to
0.534 while its capped ISE rose from 14.50 to 15.03, docs/tuning.md).
The loss is the batch mean. Diverging rollouts are frozen *before* their
state leaves the speed bound, so no NaN or inf ever enters the graph and the gradient stays finite (tested).

Gradients: ``"forward"`` is ``jax.jacfwd`` (sensitivity propagation: three
tangents carried through the scan, no trajectory tape); ``"reverse"`` is
``jax.grad`` with ``jax.checkpoint`` on the scan body.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from hoopjax import plants
from hoopjax.core import Case, ClosedLoop
from hoopjax.plants import DEFAULT_PLANT
from hoopjax.plants.hoop.defaults import SWEEP_BETA_DEG, SWEEP_DT, SWEEP_SPREAD
from hoopjax.simulation import STATUS_OK, Hardware, num_steps, rollout
from hoopjax.sweeps import AXIS, SENSOR_STREAM, Criteria, box
from hoopjax.utils import cast_floats, resolve_dtype
from tuning.config import GRAD_MODES
from tuning.parametrization import ControllerParametrization


def case_dtype(case: Case):
    """The precision a case (or a batch of them) runs in: that of its initial state."""
    return jnp.result_type(*jax.tree_util.tree_leaves(case.x0))


class Batch(NamedTuple):
    """Fixed training cases (common random numbers: the distribution's samples as the true plants and
    initial states the loop runs) and each rollout's sensor-noise key."""

    cases: Case
    keys: jax.Array

    @property
    def size(self) -> int:
        return int(jnp.shape(self.keys)[0])

    @property
    def dtype(self):
        """The rollouts' precision (that of the initial states)."""
        return case_dtype(self.cases)


def draw_batch(distribution, n: int, seed: int, dtype=None) -> Batch:
    """``n`` samples drawn exactly as ``hoopjax.sweeps.sweep`` would with this seed.

    The rollouts are split over every device of this (single-process) run when
    ``n`` divides evenly, so the jitted loss and gradient run on all of them
    (XLA partitions the vmapped rollouts; only the batch means communicate).
    """
    dtype = resolve_dtype(dtype)
    key = jax.random.key(seed)
    indices = jnp.arange(n)
    cases = jax.vmap(lambda i: distribution.case(distribution.draw(key, i, dtype)))(indices)
    # The sweep's noise keys, so a training rollout is the held-out score's rollout with its index.
    keys = jax.vmap(lambda i: jax.random.fold_in(jax.random.fold_in(key, SENSOR_STREAM), i))(indices)
    return shard(Batch(cases=cases, keys=keys))


def shard(batch: Batch) -> Batch:
    """``batch`` split over every device of this (single-process) run when its size divides
    evenly (otherwise as it is)."""
    devices = jax.devices()
    if jax.process_count() == 1 and len(devices) > 1 and batch.size % len(devices) == 0:
        mesh = Mesh(np.array(devices), (AXIS,))
        return jax.device_put(batch, NamedSharding(mesh, PartitionSpec(AXIS)))
    return batch


def replicate(tree):
    """``tree`` placed on every device (as the outputs of a step over a sharded batch are), so the
    jitted step sees the same input placement at its first call as at every later one and
    compiles once (single-process; a no-op on one device)."""
    devices = jax.devices()
    if jax.process_count() != 1 or len(devices) == 1:
        return tree
    return jax.device_put(tree, NamedSharding(Mesh(np.array(devices), (AXIS,)), PartitionSpec()))


@dataclasses.dataclass(frozen=True)
class Objective:
    """Static description of the training cost (hashable: part of the jit key)."""

    parametrization: ControllerParametrization  #: what u means: PID gains, LQI weights, ...
    nominal: object
    T: float = 40.0
    dt: float = SWEEP_DT
    energy_weight: float = 0.0
    speed_weight: float = 1.0
    speed_onset: float = 40.0
    speed_width: float = 5.0
    tail_weight: float = 1.0
    tail_saturation: float = 20.0
    failure_weight: float = 20.0
    effort_weight: float = 0.0  #: per N^2 m^2 s of the integral of tau^2
    torque_weight: float = 0.0  #: per N m of the peak |tau|
    scenario: str = "fixed_point"  #: the reference: a scenario of plant ``model``
    criteria: Criteria = Criteria()
    hardware: Hardware = Hardware()  #: the robot's actuator, sensors, friction and timing
    #: s between cuts of the state's sensitivity (0: none); changes the gradient, not the cost
    gradient_window: float = 0.0
    model: str = DEFAULT_PLANT  #: the plant (a name of :func:`hoopjax.plants.names`)

    @property
    def n_steps(self) -> int:
        return num_steps(self.T, self.dt)


class Weights(NamedTuple):
    """The success-side weights, as traced values: a trade-off front vmaps over them."""

    tail_weight: jnp.ndarray
    failure_weight: jnp.ndarray


def rollout_cost(objective: Objective, u, case: Case, reference=None, key=None, weights=None):
    """(cost, diverged) of one training rollout under gains ``parametrization(u)``.

    ``key``: the rollout's sensor-noise key (used only when the hardware has noise).
    ``weights``: :class:`Weights` in place of the objective's own (default: those).
    """
    cost, diverged, _ = gains_cost(objective, objective.parametrization(u), case, reference, key, weights)
    return cost, diverged


def gains_cost(objective: Objective, gains, case: Case, reference=None, key=None, weights=None):
    """(cost, diverged, metrics) of one rollout under ``gains``: the controller's parameters in
    the objective's parametrization (the PID's :class:`Gains`, the LQI's weights; the cost of
    :func:`rollout_cost`)."""
    tail_weight = objective.tail_weight if weights is None else weights.tail_weight
    failure_weight = objective.failure_weight if weights is None else weights.failure_weight
    dtype = case_dtype(case)
    gains = cast_floats(gains, dtype)
    controller = objective.parametrization.controller(gains, cast_floats(objective.nominal, dtype))
    if reference is None:
        reference = plants.load(objective.model).scenarios.reference_of(objective.scenario)
    reference = cast_floats(reference, dtype)
    crit = objective.criteria
    tail_start = max(objective.n_steps * objective.dt - crit.tail_window, 0.0)
    system = ClosedLoop(plant=case.plant, controller=controller, reference=reference)
    _, m = rollout(
        system.with_hardware(cast_floats(objective.hardware, dtype)),
        case.x0,
        jnp.asarray(objective.dt, dtype),
        objective.n_steps,
        record=False,
        omega_a_limit=jnp.asarray(crit.omega_a_max, dtype),
        error_limit=jnp.asarray(crit.error_limit, dtype),
        tail_start=jnp.asarray(tail_start, dtype),
        remat=True,
        key=key,
        gradient_window=window_steps(objective),
    )
    diverged = m.status != STATUS_OK
    T = objective.n_steps * objective.dt
    window = min(crit.tail_window, T)
    tail = m.tail_ise / (crit.tolerance**2 * window)
    s = objective.tail_saturation

    def barrier(peak):  # grows smoothly as the actuator's peak speed nears the bound
        return objective.speed_weight * jax.nn.softplus(
            (peak - objective.speed_onset) / objective.speed_width
        )

    survivor = (
        jnp.minimum(m.ise, crit.ise_cap)
        + objective.energy_weight * m.actuator_speed_integral
        + barrier(m.max_abs_omega_a)
        + tail_weight * s * jnp.tanh(tail / s)
        + objective.effort_weight * m.effort
        + objective.torque_weight * m.max_abs_tau
    )
    # A diverged rollout costs the most a survivor could (speed at the bound all along),
    # with no gradient: freezing early must never look cheaper than surviving.
    worst = (
        crit.ise_cap
        + objective.energy_weight * crit.omega_a_max**2 * T
        + barrier(crit.omega_a_max)
        + tail_weight * s
        # The effort and peak-torque terms have no bound: a diverged rollout keeps its own.
        + objective.effort_weight * m.effort
        + objective.torque_weight * m.max_abs_tau
    )
    # ... plus a term that falls as the divergence comes later (the interpolated crossing
    # time of the speed bound is differentiable), so diverged rollouts steer the gradient too.
    lateness = jnp.clip(m.failure_time / T, 0.0, 1.0)
    failed = worst + failure_weight * (1.0 - jnp.where(diverged, lateness, 1.0))
    return jnp.where(diverged, failed, survivor), diverged, m


def window_steps(objective: Objective) -> int:
    """Steps between cuts of the state's sensitivity (0: none)."""
    if not objective.gradient_window:
        return 0
    return max(round(objective.gradient_window / objective.dt), 1)


def per_rollout_cost(objective: Objective, u, batch: Batch, weights=None):
    """(cost_i, diverged_i) for every training rollout."""
    return jax.vmap(lambda case, key: rollout_cost(objective, u, case, key=key, weights=weights))(
        batch.cases, batch.keys
    )


def loss(objective: Objective, u, batch: Batch):
    """The training loss: mean rollout cost over the batch."""
    cost, _ = per_rollout_cost(objective, u, batch)
    return jnp.mean(cost)


def per_rollout_jacobian(objective: Objective, u, batch: Batch, mode: str = "forward", weights=None):
    """(cost_i, d cost_i / d u) for every rollout, shape (n,) and (n, 3).

    forward: ``jacfwd`` of the vector of costs (three tangents through the scan);
    reverse: ``vmap`` over rollouts of ``value_and_grad`` (checkpointed scan).
    """
    if mode == "forward":
        costs = lambda v: (per_rollout_cost(objective, v, batch, weights)[0],) * 2  # noqa: E731
        jac, cost = jax.jacfwd(costs, has_aux=True)(u)
        return cost, jac
    if mode == "reverse":
        one = jax.value_and_grad(lambda v, s, k: rollout_cost(objective, v, s, key=k, weights=weights)[0])
        return jax.vmap(one, in_axes=(None, 0, 0))(u, batch.cases, batch.keys)
    raise ValueError(f"grad mode must be one of {', '.join(GRAD_MODES)}, got {mode!r}")


def loss_and_grad(objective: Objective, u, batch: Batch, mode: str = "forward"):
    """(loss, d loss / d u), exactly, by forward- or reverse-mode autodiff."""
    cost, jac = per_rollout_jacobian(objective, u, batch, mode)
    return jnp.mean(cost), jnp.mean(jac, axis=0)


class RobustGradient(NamedTuple):
    loss: jnp.ndarray
    grad: jnp.ndarray
    masked: jnp.ndarray  #: rollouts whose gradient was not finite (dropped)
    clipped: jnp.ndarray  #: rollouts whose gradient norm was clipped
    median_norm: jnp.ndarray  #: median per-rollout gradient norm (the clipping scale)


def robust_gradient(
    objective: Objective, u, batch: Batch, mode: str = "forward", clip_factor: float = 3.0, weights=None
):
    """Training gradient: per-rollout gradients clipped to ``clip_factor`` x their median norm.

    The closed loop is chaotic where the actuator keeps swinging: there the
    sensitivity of a 40-s cost to the gains grows exponentially (measured on
    256 rollouts of the default box at the paper's gains: median per-rollout
    gradient norm 8, 99th percentile 4,200, largest 9e8; docs/tuning.md). Clipping each
    rollout's gradient to a multiple of the batch median, and dropping any
    non-finite one, keeps the step direction set by the well-conditioned
    majority. The loss itself is not changed. ``weights``: :class:`Weights` in place of the
    objective's own (traced: a front of weightings vmaps over them).
    """
    cost, jac = per_rollout_jacobian(objective, u, batch, mode, weights)
    finite = jnp.all(jnp.isfinite(jac), axis=1)
    jac = jnp.where(finite[:, None], jac, 0.0)
    norms = jnp.linalg.norm(jac, axis=1)
    # Diverged rollouts carry exactly zero gradient; the scale comes from the others.
    informative = finite & (norms > 0)
    median = jnp.nan_to_num(jnp.nanmedian(jnp.where(informative, norms, jnp.nan)))
    cap = clip_factor * median + 1e-12
    scale = jnp.where(norms > cap, cap / jnp.maximum(norms, 1e-30), 1.0)
    grad = jnp.sum(jac * scale[:, None], axis=0) / batch.size
    return RobustGradient(
        loss=jnp.mean(cost),
        grad=grad,
        masked=jnp.sum(~finite),
        clipped=jnp.sum(norms > cap),
        median_norm=median,
    )


def default_training_distribution(
    nominal=None, spread: float = SWEEP_SPREAD, beta_deg: float = SWEEP_BETA_DEG
):
    """The hoop's sweep box: m_h, I_h, m_a, I_a x U[1 - spread, 1 + spread], beta ~ U[-beta_deg,
    beta_deg] (any plant's, for a scenario: its ``distributions.scenario_box``)."""
    return box(spread, beta_deg, nominal=nominal)
