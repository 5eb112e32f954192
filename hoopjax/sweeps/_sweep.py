"""Monte-Carlo sweeps: many closed-loop rollouts in one jitted, vmapped, sharded program.

Work is split into chunks of a fixed size (one compile per sweep; memory flat
in the number of rollouts). Each chunk's global indices are sharded over every
device of a 1-D ``jax.sharding.Mesh`` -- all processes' devices after
``jax.distributed.initialize`` -- and each device runs ``vmap(rollout)`` on its
shard under ``jax.shard_map`` (no communication: rollouts are independent).
Results are gathered to every process with ``process_allgather``.
A rollout's sample and result depend only on the seed and its global index.
"""

from __future__ import annotations

import functools
import math
import sys
import time
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from hoopjax import plants
from hoopjax._pytree import cast_floats, resolve_dtype
from hoopjax._validate import require_memory, require_positive
from hoopjax.core import (
    DEFAULT_ERROR_LIMIT,
    DEFAULT_TAIL_WINDOW,
    STATUS_LOST_TRACK,
    STATUS_NAMES,
    STATUS_OK,
    AbstractBox,
    AbstractController,
    AbstractDistribution,
    ClosedLoop,
    Hardware,
    Metrics,
    Reference,
    num_steps,
    rollout,
    validate_system,
)

DEFAULT_CHUNK_PER_DEVICE = 8192
LANES = 64
#: XLA hoists loop invariants differently in one- and multi-device programs and then
#: reassociates around them, which changes rounding; without the hoisting the per-device
#: program, and so every result, is the same whatever the device count (tests/test_sweeps.py).
COMPILER_OPTIONS = {"xla_disable_hlo_passes": "while-loop-invariant-code-motion"}
AXIS = "rollouts"
#: Sensor noise of rollout i comes from fold_in(fold_in(key(seed), SENSOR_STREAM), i): independent
#: of the plant draw and of chunking, device and process counts.
SENSOR_STREAM = 0x5E5


class Criteria(NamedTuple):
    """What counts as success (paper's fixed-point task, project defaults)."""

    omega_a_max: float = 100.0  #: rad/s, bound on |omega_a| throughout (also the freeze bound)
    tail_window: float = DEFAULT_TAIL_WINDOW  #: s, the final window in which the error is judged
    tolerance: float = 0.01  #: m, max |o_e| allowed over the final window
    ise_cap: float = 20.0  #: m^2 s, cap on ISE (a failed rollout counts the cap)
    error_limit: float = DEFAULT_ERROR_LIMIT  #: m, bound on |o_e| throughout (beyond it: lost track)

    def describe(self) -> str:
        return (
            f"|omega_a| <= {self.omega_a_max:g} rad/s and |o_e| <= {self.error_limit:g} m throughout, the "
            f"run finite, and |o_e| <= {self.tolerance:g} m over the final {self.tail_window:g} s; a failed "
            f"rollout's ISE (diverged or lost track) counts as {self.ise_cap:g} m^2 s in mean_capped_ise"
        )


#: Units of the fields of a sweep summary.
SUMMARY_UNITS = {
    "median_ise": "m^2 s",
    "mean_capped_ise": "m^2 s",
    "median_settling_time": "s",
    "max_abs_omega_a_p99": "rad/s",
    "max_abs_tau_p95": "N m",
    "max_abs_tau_median": "N m",
    "wall_time_s": "s",
    "compile_time_s": "s",
    "T": "s",
    "dt": "s",
    "rates": "fraction of rollouts",
}


#: The rollouts each statistic of a summary is taken over.
TAKEN_OVER = {
    "success_rate": "all rollouts",
    "diverged_rate": "all rollouts (frozen at the speed bound or at a non-finite state)",
    "lost_track_rate": "all rollouts (frozen where |o_e| left criteria.error_limit)",
    "mean_capped_ise": "all rollouts (a failed one counts the cap)",
    "median_ise": "the rollouts that did not fail",
    "median_settling_time": "the successful rollouts",
    "max_abs_omega_a_p99": "all rollouts",
    "max_abs_tau_p95": "the rollouts that did not fail",
    "max_abs_tau_median": "the rollouts that did not fail",
}


def outcome(metrics: Metrics, criteria: Criteria):
    """(success, failed, capped ISE) per rollout from its metrics (jittable).

    failed: frozen at the speed bound, at a non-finite state, or where the tracking error left
    its bound (its ISE counts as the cap); :func:`split_failures` tells these apart.
    """
    failed = metrics.status != STATUS_OK
    success = (
        ~failed
        & jnp.isfinite(metrics.ise)
        & (metrics.max_abs_omega_a <= criteria.omega_a_max)
        & (metrics.tail_max_abs_error <= criteria.tolerance)
    )
    capped = jnp.where(failed, criteria.ise_cap, jnp.minimum(metrics.ise, criteria.ise_cap))
    return success, failed, capped


def failure_margin(metrics: Metrics, criteria: Criteria, horizon, dt, settling: bool = False):
    r"""How far a rollout is from failing: continuous, and positive exactly where the rollout
    failed (its status is not ok: it diverged or lost track); jittable, and differentiable where
    the metrics are.

    .. math::

        \mu = \begin{cases}
        \max\big(\max_t|\omega_a| / \omega_{\max} - 1,\ \max_t e - 1,\ -1 / (1 + r)\big)
            & \text{ran to the end (status ok)} \\
        1 - t_f / (T + \Delta t) & \text{frozen at } t_f \text{ (diverged or lost track)}
        \end{cases}

    with ``e`` the plant's :meth:`~hoopjax.core.AbstractPlant.excursion` toward its failure mode
    (for the hoop: the pendulum's height, 1 at the top, past which it goes around and runs away;
    0 for a plant without one), ``r`` the final window's max |o_e| over ``criteria.tolerance``
    (a loop near the edge of stability settles ever more slowly, and ``-1 / (1 + r)`` rises to
    0), and :math:`+\infty` for a non-finite run. A rollout frozen at its failure time
    ``t_f <= T`` has a margin in ``(0, 1]``, larger the earlier it failed; one that ran to the
    end, a margin in ``[-1, 0]`` (with ``settling=True``, up to ``r - 1``). Where the speed bound
    is first reached near the end of the run the margin is continuous across it to within
    ``dt / (T + dt)`` (``t_f`` is interpolated inside the step, so it is differentiable); a peak
    that crosses the bound earlier makes it jump to ``1 - t_f / (T + dt)``, and so does the
    lost-track bound (the metrics keep no peak tracking error). ``settling=True`` also counts the
    final window's
    ``max|o_e| / criteria.tolerance - 1`` for a rollout that ran to the end, so that the margin is
    positive exactly where the rollout is not a success of :func:`outcome`.
    ``horizon``: T (s), ``dt``: the step (s).
    """
    failed = metrics.status != STATUS_OK
    approach = metrics.max_abs_omega_a / criteria.omega_a_max - 1.0
    if metrics.max_excursion is not None:
        # The plant's own precursor: the hoop's pendulum swings ever higher before it goes over
        # the top (measured: the failures' neighbours rank first by it, not by speed).
        approach = jnp.maximum(approach, metrics.max_excursion - 1.0)
    tail = metrics.tail_max_abs_error / criteria.tolerance
    if settling:
        ratio = jnp.maximum(approach, tail - 1.0)
    else:
        # A loop near the edge of stability settles ever more slowly: its final-window error grows
        # without bound, and -1 / (1 + tail) rises to 0 (measured: failures sit among slow settlers).
        ratio = jnp.maximum(approach, -1.0 / (1.0 + tail))
    frozen = 1.0 - jnp.minimum(metrics.failure_time, horizon) / (horizon + dt)
    margin = jnp.where(failed, frozen, ratio)
    return jnp.where((jnp.isfinite(metrics.ise) & jnp.isfinite(margin)) | failed, margin, jnp.inf)


def _check_points(distribution, points) -> np.ndarray:
    """``points`` as a float64 array ``(n, dimension)`` in the unit cube of ``distribution``, or a
    ValueError that says what is wrong."""
    if not isinstance(distribution, AbstractBox):
        raise ValueError(
            f"points need a distribution with unit-cube coordinates (an AbstractBox); "
            f"{type(distribution).__name__} has none"
        )
    points = np.asarray(points, np.float64)
    d = distribution.dimension
    if points.ndim != 2 or points.shape[1] != d or len(points) < 1:
        raise ValueError(
            f"points must have shape (n, {d}) with n >= 1 (one row per rollout), got {points.shape}"
        )
    if not np.all(np.isfinite(points)) or points.min() < 0 or points.max() > 1:
        raise ValueError("points must be finite and inside the unit cube [0, 1]")
    return points


def split_failures(status: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(diverged, lost track) per rollout from its status codes, on the host.

    diverged: frozen at the speed bound or at a non-finite state; lost track: frozen where the
    tracking error left ``Criteria.error_limit``. (Computed after the run, so that the compiled
    program, and with it every rounding XLA chooses, is that of a sweep without the split.)
    """
    status = np.asarray(status)
    lost = status == STATUS_LOST_TRACK
    return (status != STATUS_OK) & ~lost, lost


class SweepResult(NamedTuple):
    """Per-rollout arrays (numpy, length n) and a JSON-ready summary."""

    metrics: dict
    samples: dict
    summary: dict


def _summarize(metrics: dict, n: int, devices: int, processes: int, wall: float, steps: int) -> dict:
    success, diverged, lost = metrics["success"], metrics["diverged"], metrics["lost_track"]
    failed = diverged | lost
    ok_ise = metrics["ise"][~failed]
    settled = metrics["settling_time"][success]
    return {
        "n": n,
        "devices": devices,
        "processes": processes,
        "success_rate": float(success.mean()),
        "diverged_rate": float(diverged.mean()),
        "lost_track_rate": float(lost.mean()),
        "median_ise": float(np.median(ok_ise)) if ok_ise.size else None,
        "mean_capped_ise": float(metrics["capped_ise"].mean()),
        "median_settling_time": float(np.median(settled)) if settled.size else None,
        "max_abs_omega_a_p99": float(np.percentile(metrics["max_abs_omega_a"], 99)),
        # Peak torque among the rollouts that did not diverge (a diverged one's peak is its runaway).
        "max_abs_tau_p95": float(np.percentile(metrics["max_abs_tau"][~failed], 95)) if ok_ise.size else None,
        "max_abs_tau_median": float(np.median(metrics["max_abs_tau"][~failed])) if ok_ise.size else None,
        "wall_time_s": wall,  # excluding compilation
        "rollouts_per_s": n / wall if wall > 0 else None,
        "rollout_steps_per_s": n * steps / wall if wall > 0 else None,
    }


class ChunkInputs(NamedTuple):
    """Everything numeric a chunk needs besides its indices (replicated on every device).

    Passed as arguments, not closed over, so that XLA constant-folds nothing
    that depends on them: the per-device program is then the same whatever
    the device count, and so are its floating-point results.
    """

    key: jax.Array
    controller: AbstractController
    reference: Reference
    hardware: Hardware
    dt: jax.Array
    omega_a_limit: jax.Array
    error_limit: jax.Array
    tail_start: jax.Array


def chunk_inputs(
    controller, reference, *, seed, dt, n_steps, criteria: Criteria, dtype, hardware: Hardware | None = None
) -> ChunkInputs:
    return ChunkInputs(
        key=jax.random.key(seed),
        controller=cast_floats(controller, dtype),
        reference=cast_floats(reference, dtype),
        hardware=cast_floats(hardware or Hardware(), dtype),
        dt=jnp.asarray(dt, dtype),
        omega_a_limit=jnp.asarray(criteria.omega_a_max, dtype),
        error_limit=jnp.asarray(criteria.error_limit, dtype),
        # The final window, or the whole run if that is shorter.
        tail_start=jnp.asarray(max(n_steps * dt - criteria.tail_window, 0.0), dtype),
    )


def rollout_one(distribution, n_steps: int, criteria: Criteria, dtype, item, inputs: ChunkInputs):
    """Rollout ``item`` of a sweep: its sample, its closed loop, its metrics and outcome.

    ``item``: the rollout's index (its sample drawn by the distribution), or ``(index, point)``
    (its sample at the cube point of an :class:`~hoopjax.core.AbstractBox`)."""
    index, point = item if isinstance(item, tuple) else (item, None)
    sample = distribution.draw(inputs.key, index, dtype) if point is None else distribution.at(point, dtype)
    case = distribution.case(sample)
    system = ClosedLoop(plant=case.plant, controller=inputs.controller, reference=inputs.reference)
    _, metrics = rollout(
        system.with_hardware(inputs.hardware),
        case.x0,
        inputs.dt,
        n_steps,
        record=False,
        omega_a_limit=inputs.omega_a_limit,
        error_limit=inputs.error_limit,
        tail_start=inputs.tail_start,
        key=jax.random.fold_in(jax.random.fold_in(inputs.key, SENSOR_STREAM), index),
    )
    return metrics, outcome(metrics, criteria), sample


def make_chunk_runner(distribution, *, n_steps: int, criteria: Criteria, dtype, mesh: Mesh):
    """A jitted ``(items, ChunkInputs) -> (metrics, outcome, samples)`` sharded over ``mesh``
    (``items``: indices, or ``(indices, points)``; see :func:`rollout_one`)."""

    def one(item, inputs: ChunkInputs):
        return rollout_one(distribution, n_steps, criteria, dtype, item, inputs)

    spec = PartitionSpec(AXIS)
    # check_vma=False: constant initial states are not "varying"; rollouts never communicate.
    shard = jax.shard_map(
        jax.vmap(one, in_axes=(0, None)),
        mesh=mesh,
        in_specs=(spec, PartitionSpec()),
        out_specs=spec,
        check_vma=False,
    )
    return jax.jit(shard)


def compile_chunk_runner(
    distribution, inputs: ChunkInputs, *, n_steps, criteria, devices, chunk, point_dimension=None
):
    """The compiled program for chunks of ``chunk`` rollouts over ``devices`` (cached); with
    ``point_dimension``, for chunks of ``(indices, points)`` with points of that many coordinates."""
    leaves, treedef = jax.tree_util.tree_flatten(inputs)
    avals = tuple((leaf.shape, leaf.dtype) for leaf in leaves)
    dtype_name = np.dtype(inputs.dt.dtype).name
    # The flag changes the compiled code but is in no key of JAX's: it is in this cache's.
    unoptimized = bool(jax.config.read("jax_disable_most_optimizations"))
    return _compiled_chunk_runner(
        distribution, n_steps, criteria, dtype_name, tuple(devices), chunk, treedef, avals, point_dimension,
        unoptimized,
    )  # fmt: skip


@functools.lru_cache(maxsize=16)
def _compiled_chunk_runner(
    distribution, n_steps, criteria, dtype_name, devices, chunk, treedef, avals, point_dimension, unoptimized
):
    """The compiled sweep program for one static configuration, reused by later sweeps.

    Repeated sweeps that change only numbers (gains, seed, reference parameters)
    skip the ~3 s compile: random search and CMA-ES evaluate hundreds of gains.
    """
    mesh = Mesh(np.array(devices), (AXIS,))
    run = make_chunk_runner(
        distribution, n_steps=n_steps, criteria=criteria, dtype=np.dtype(dtype_name), mesh=mesh
    )
    sharding = NamedSharding(mesh, PartitionSpec(AXIS))
    items = jax.ShapeDtypeStruct((chunk,), np.int32, sharding=sharding)
    if point_dimension is not None:
        items = (
            items,
            jax.ShapeDtypeStruct((chunk, point_dimension), np.dtype(dtype_name), sharding=sharding),
        )
    inputs = jax.tree_util.tree_unflatten(treedef, [jax.ShapeDtypeStruct(shape, dt) for shape, dt in avals])
    return run.lower(items, inputs).compile(compiler_options=COMPILER_OPTIONS)


class ShardRunner:
    """The sweep's program on every device: one single-device executable of the same program per
    device, each given its own shard of a chunk (dispatched without waiting).

    Not one SPMD program over a mesh of the devices: XLA compiles that differently from the
    one-device program and rounds differently where the sampled loop's sensors come in (measured:
    33 of 256 rollouts differ with sensor noise, docs/sweeps.md), while single-device programs
    give the same bits on any device and for any shard size. Shards are laid out in the order
    of ``devices`` (process-major, as ``jax.devices()`` lists them); a process runs its own
    devices' shards and the processes' results are joined in that order.
    """

    def __init__(
        self,
        distribution,
        inputs: ChunkInputs,
        *,
        n_steps,
        criteria,
        devices,
        shard: int,
        point_dimension=None,
    ):
        here = jax.process_index()
        self.devices = list(devices)
        if [d.process_index for d in self.devices] != sorted(d.process_index for d in self.devices):
            raise ValueError("devices must be listed process by process (as jax.devices() lists them)")
        self.shard = shard
        self.local = [(j, d) for j, d in enumerate(self.devices) if d.process_index == here]
        # One compile per device, in parallel: XLA compiles without holding the interpreter.
        from concurrent.futures import ThreadPoolExecutor

        def compile_for(device):
            return compile_chunk_runner(
                distribution, inputs, n_steps=n_steps, criteria=criteria, devices=[device], chunk=shard,
                point_dimension=point_dimension,
            )  # fmt: skip

        with ThreadPoolExecutor(max_workers=max(1, len(self.local))) as pool:
            self.programs = list(pool.map(compile_for, [d for _, d in self.local]))
        self.inputs = [
            jax.device_put(inputs, NamedSharding(Mesh(np.array([d]), (AXIS,)), PartitionSpec()))
            for _, d in self.local
        ]

    @property
    def chunk(self) -> int:
        """Rollouts per dispatch: one shard per device, over every process."""
        return self.shard * len(self.devices)

    def launch(self, items) -> list:
        """Start the chunk ``items`` (``chunk`` global rollout indices, or ``(indices, points)``);
        returns the pending shards."""
        out = []
        for (j, d), program, inputs in zip(self.local, self.programs, self.inputs, strict=True):
            sharding = NamedSharding(Mesh(np.array([d]), (AXIS,)), PartitionSpec(AXIS))
            rows = slice(j * self.shard, (j + 1) * self.shard)
            shard = jax.tree_util.tree_map(lambda x, rows=rows: x[rows], items)
            out.append(program(jax.device_put(shard, sharding), inputs))
        return out

    def gather(self, pending: list):
        """The chunk's results on the host, in global order (joined over processes)."""
        local = jax.tree_util.tree_map(lambda *xs: np.concatenate([np.asarray(x) for x in xs]), *pending)
        if jax.process_count() == 1:
            return local
        from jax.experimental import multihost_utils

        return jax.tree_util.tree_map(
            lambda x: np.asarray(multihost_utils.process_allgather(x, tiled=True)), local
        )


def _progress(total: int, enabled: bool, desc: str):
    from tqdm.auto import tqdm

    return tqdm(total=total, disable=not enabled, desc=desc, unit="rollout", unit_scale=True, leave=False)


def sweep(
    distribution=None,
    *,
    n: int | None = None,
    seed: int = 0,
    gains=None,
    controller: AbstractController | None = None,
    reference: Reference | None = None,
    T: float | None = None,
    dt: float | None = None,
    chunk: int | None = None,
    criteria: Criteria = Criteria(),
    dtype=None,
    devices=None,
    progress: bool = True,
    hardware: Hardware | None = None,
    points=None,
) -> SweepResult:
    """Run ``n`` closed-loop rollouts drawn from ``distribution`` and summarize them.

    ``distribution``: any :class:`~hoopjax.core.AbstractDistribution` (frozen, hashable): the
    hoop's :class:`Box` or :class:`Grid`, another plant's, or your own.

    Defaults: the default plant's box (the hoop's: m_h, I_h, m_a, I_a x U[0.5, 1.5], beta ~
    U[-20, 20] deg, the paper's initial state), the distribution's nominal controller (the
    hoop's: the paper's gains (16, 7, 4)), fixed-point reference o_ref = 1 m, the horizon and
    step of the distribution's plant (the hoop's: T = 40 s, dt = 2.5 ms), float32, every
    visible device. ``gains`` go to the distribution's nominal controller; ``controller`` (any
    controller, such as :class:`~hoopjax.control.LQI`) overrides them. ``hardware``: the
    actuator, sensors, friction and timing shared by every rollout (default:
    the paper's ideal loop); the sensor noise of each rollout has its own key.
    A ``Grid`` runs each grid point once (``n`` defaults to the grid size).
    ``points``: cube points ``(n, dimension)`` of an :class:`~hoopjax.core.AbstractBox`, rollout
    ``i`` running the box's sample at ``points[i]`` instead of a draw (searches and importance
    sampling choose them; ``n`` defaults to their number); each keeps its index's sensor noise.
    """
    if distribution is None:
        distribution = plants.load(plants.DEFAULT_PLANT).distributions.box()
    if not isinstance(distribution, AbstractDistribution):
        raise ValueError(
            "distribution must subclass hoopjax.sweeps.AbstractDistribution (a Box, a Grid, or your own with "
            f"draw, case, nominal_case, columns and nominal_controller); got {type(distribution).__name__}"
        )
    if T is None or dt is None:
        if distribution.model not in plants.names():
            raise ValueError(
                f"T and dt have no default for a distribution of {distribution.model or 'no registered'} "
                "model: give both"
            )
        defaults = plants.load(distribution.model).defaults
        T = defaults.SWEEP_T if T is None else T
        dt = defaults.SWEEP_DT if dt is None else dt
    if points is not None:
        points = _check_points(distribution, points)
        n = len(points) if n is None else n
        if n != len(points):
            raise ValueError(f"n = {n} rollouts for {len(points)} points: give one point per rollout")
    if n is None:
        n = distribution.size or 4096
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n < 2**31:
        raise ValueError(f"n must be a positive integer below 2^31 (rollout indices are int32), got {n!r}")
    if distribution.size is not None and n != distribution.size:
        raise ValueError(f"a grid of {distribution.size} points runs n = {distribution.size}, got n = {n}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**63:
        raise ValueError(f"seed must be an integer in [0, 2^63), got {seed!r}")
    dtype = resolve_dtype(dtype)
    # The per-rollout results (about 40 values each) are held as chunks, joined, then saved.
    require_memory(
        3 * 40 * n * np.dtype(dtype).itemsize,
        f"n = {n} rollouts' results",
        "run fewer rollouts per sweep (results of separate seeds can be joined)",
    )
    n_steps = num_steps(T, dt)
    require_positive("criteria.omega_a_max", criteria.omega_a_max)
    require_positive("criteria.error_limit", criteria.error_limit)
    require_positive("criteria.tolerance", criteria.tolerance)
    require_positive("criteria.ise_cap", criteria.ise_cap)
    require_positive("criteria.tail_window", criteria.tail_window)
    if controller is None:
        controller = distribution.nominal_controller(gains)
    reference = reference or distribution.reference()
    hardware = hardware or Hardware()
    centre = distribution.nominal_case()
    validate_system(
        ClosedLoop(plant=centre.plant, controller=controller, reference=reference).with_hardware(hardware),
        dt=dt,
        n_steps=n_steps,
    )

    devices = list(jax.devices() if devices is None else devices)
    if not devices:
        raise ValueError("devices must name at least one JAX device (default: all of them, jax.devices())")
    n_dev = len(devices)
    requested_chunk = chunk
    if chunk is None:
        chunk = DEFAULT_CHUNK_PER_DEVICE * n_dev
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise ValueError(f"chunk must be a positive integer, got {chunk!r}")
    # Balance the chunks (the last one is not mostly padding) and give every device an equal shard.
    # Shards are whole multiples of LANES so that XLA's vectorized loops have no scalar
    # remainder: every rollout then runs the same instructions, and results are bitwise
    # independent of chunk size and device count.
    requested = chunk
    n_chunks = math.ceil(n / chunk)
    chunk = n_dev * LANES * math.ceil(math.ceil(n / n_chunks) / (n_dev * LANES))
    n_chunks = math.ceil(n / chunk)  # rounding up to whole lanes may leave fewer chunks to run
    if requested_chunk is not None and chunk != requested:
        import warnings

        warnings.warn(
            f"chunk {requested} runs as {n_chunks} chunk(s) of {chunk} rollouts: chunks are balanced and "
            f"whole multiples of {LANES} per device ({n_dev} device(s)), so that results are the same "
            "for any chunking",
            UserWarning,
            stacklevel=2,
        )
    inputs = chunk_inputs(
        controller,
        reference,
        seed=seed,
        dt=dt,
        n_steps=n_steps,
        criteria=criteria,
        dtype=dtype,
        hardware=hardware,
    )

    if points is not None:
        points = np.asarray(points, dtype)

    def indices(start):
        # Padding repeats the last index (and point); padded results are dropped.
        index = np.minimum(np.arange(start, start + chunk), n - 1).astype(np.int32)
        return index if points is None else (index, points[index])

    starts = list(range(0, n, chunk))
    if progress and jax.process_index() == 0:
        from tqdm.auto import tqdm

        tqdm.write(
            f"sweep: compiling the rollout program for chunks of {chunk} rollouts x {n_steps} steps "
            "(5-30 s, once per configuration)",
            file=sys.stderr,
        )
    t_compile = time.perf_counter()
    runner = ShardRunner(
        distribution, inputs, n_steps=n_steps, criteria=criteria, devices=devices, shard=chunk // n_dev,
        point_dimension=None if points is None else distribution.dimension,
    )  # fmt: skip
    compile_time = time.perf_counter() - t_compile
    parts = []
    t0 = time.perf_counter()
    with _progress(n, progress and jax.process_index() == 0, "sweep") as bar:
        pending = (starts[0], runner.launch(indices(starts[0])))
        for i in range(len(starts)):
            start, out = pending
            if i + 1 < len(starts):  # dispatch the next chunk before waiting on this one
                pending = (starts[i + 1], runner.launch(indices(starts[i + 1])))
            host = runner.gather(out)
            parts.append(jax.tree_util.tree_map(lambda x, m=min(chunk, n - start): x[:m], host))
            bar.update(min(chunk, n - start))
    wall = time.perf_counter() - t0
    metrics, (success, _, capped), sample = jax.tree_util.tree_map(lambda *xs: np.concatenate(xs), *parts)
    per_rollout = {name: np.asarray(value) for name, value in metrics.arrays().items()}
    diverged, lost = split_failures(per_rollout["status"])
    per_rollout.update(success=success, diverged=diverged, capped_ise=capped, lost_track=lost)
    # On the host, after the run: the compiled program is that of a sweep without it.
    per_rollout["margin"] = np.asarray(failure_margin(metrics, criteria, n_steps * dt, dt))
    samples = distribution.columns(sample)
    summary = _summarize(per_rollout, n, n_dev, jax.process_count(), wall, n_steps)
    summary.update(
        compile_time_s=compile_time,
        seed=seed,
        T=T,
        dt=dt,
        chunk=chunk,
        dtype=str(np.dtype(dtype)),
        success_definition=criteria.describe(),
        units=SUMMARY_UNITS,
        taken_over=TAKEN_OVER,
        status_codes={str(code): message for code, message in STATUS_NAMES.items()},
    )
    return SweepResult(metrics=per_rollout, samples=samples, summary=summary)


def initialize_distributed(
    coordinator: str, num_processes: int, process_id: int, timeout: float = 60
) -> None:
    """Join a multi-process run with ``jax.distributed`` (CPU collectives over gloo).

    ``timeout`` (s): how long to wait for every process to join, and how long a silent peer
    is tolerated before the run is abandoned (JAX's own defaults are 300 s and 100 s).
    """
    if num_processes < 1 or not 0 <= process_id < num_processes:
        raise ValueError(f"process id must be in [0, {num_processes}), got {process_id}")
    host, sep, port = coordinator.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ValueError(f"coordinator must be host:port, got {coordinator!r}")
    try:
        jax.config.update("jax_cpu_collectives_implementation", "gloo")
    except (AttributeError, ValueError):  # newer JAX: gloo is the default
        pass
    seconds = max(1, math.ceil(timeout))
    jax.distributed.initialize(
        coordinator_address=coordinator,
        num_processes=num_processes,
        process_id=process_id,
        initialization_timeout=seconds,
        heartbeat_timeout_seconds=seconds,
        shutdown_timeout_seconds=seconds,
    )
