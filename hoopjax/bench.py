"""The standard throughput benchmark (``hoopjax bench``).

Workload: 10,000 closed-loop rollouts, plants x U[0.9, 1.1] of nominal (m_h,
I_h, m_a, I_a), beta ~ U[-0.1, 0.1] rad, the paper's gains and initial state,
fixed-point reference, 4,000 RK4 steps of dt = 0.01 s, float32, every visible
device. Compile time is measured apart from the timed runs.

Another registered plant (``model``) runs the same: its own box at +-10 % of its nominal masses and
inertias, slopes up to 0.1 rad, its nominal PID and its sweep's reference (the sphere's: from 3 m
to the origin, slopes rising in any direction); :func:`run_model_comparison` times it and the hoop
in one run.

``hardware`` times the same workload with a robot's hardware in the loop;
:func:`run_comparison` times the ideal loop and a realistic one in one run
(default :data:`REALISTIC`: 10 N m torque limit, 50 Hz sampled control (two
plant steps per period), one period of delay, sensor noise and 4096-count
encoders) and reports the ratio of their rollout-steps/s (plant RK4 steps).
"""

from __future__ import annotations

import math
import platform
import statistics
import time

import jax
import numpy as np

from hoopjax import plants
from hoopjax._pytree import resolve_dtype
from hoopjax.control import Controller, Gains, fixed_point
from hoopjax.model import SCALED_FIELDS, pendulum
from hoopjax.robot import RobotSettings
from hoopjax.simulation import Hardware
from hoopjax.sweeps import Box, Criteria, ShardRunner, chunk_inputs

STANDARD = dict(n=10_000, steps=4_000, dt=0.01, spread=0.1, beta=0.1)
BENCH_DT = STANDARD["dt"]
#: The realistic loop of the comparison benchmark.
REALISTIC = RobotSettings(
    torque_limit=10.0,
    control_rate=50.0,
    delay=1,
    noise={"o": 5e-4, "omega": 0.01, "theta_a": 1e-3, "omega_a": 0.02},
    encoder_counts=4096.0,
)


#: Bytes one rollout of the benchmark holds on its device (its loop state, the RK4 stages'
#: temporaries, its results and index), generously: XLA keeps the whole batch at once.
BYTES_PER_ROLLOUT = 2048


def check_memory(n: int) -> None:
    """Refuse, before any allocation, a batch that would not fit (ValueError with the estimate)."""
    from hoopjax._validate import require_memory

    require_memory(
        n * BYTES_PER_ROLLOUT,
        f"a benchmark of n = {n} rollouts, held at once,",
        "benchmark fewer rollouts (the throughput is flat above about 10^4)",
    )


def standard_distribution(spread: float = 0.1, beta: float = 0.1) -> Box:
    return Box(factors=tuple((name, (1 - spread, 1 + spread)) for name in SCALED_FIELDS), beta=(-beta, beta))


def workload(model: str = plants.DEFAULT_PLANT):
    """(distribution, controller, reference) of plant ``model``'s benchmark (module docstring)."""
    if model == plants.DEFAULT_PLANT:
        return standard_distribution(), Controller(Gains(), pendulum()), fixed_point()
    box = plants.load(model).distributions.box(STANDARD["spread"], math.degrees(STANDARD["beta"]))
    return box, box.nominal_controller(), box.reference()


def run_benchmark(
    *,
    n: int = 10_000,
    steps: int = 4_000,
    dt: float = BENCH_DT,
    repeats: int = 3,
    seed: int = 0,
    dtype=None,
    hardware: Hardware | None = None,
    progress=None,
    model: str = plants.DEFAULT_PLANT,
) -> dict:
    """Time the standard workload of plant ``model`` (float32 unless ``dtype`` says otherwise);
    returns a JSON-ready dict.

    ``progress``: a callable given a one-line description of each of its ``repeats + 2`` phases
    (compile, warm-up, timed runs).
    """
    if n < 1 or steps < 1 or repeats < 1:
        raise ValueError("n, steps and repeats must be positive")
    dtype = resolve_dtype(dtype)
    devices = jax.devices()
    n_pad = len(devices) * -(-n // len(devices))
    distribution, controller, reference = workload(model)
    criteria = Criteria()
    inputs = chunk_inputs(
        controller,
        reference,
        seed=seed,
        dt=dt,
        n_steps=steps,
        criteria=criteria,
        dtype=dtype,
        hardware=hardware,
    )
    say = progress or (lambda message: None)
    indices = np.minimum(np.arange(n_pad), n - 1).astype(np.int32)
    say(f"compiling the benchmark program for {n_pad} rollouts x {steps} steps (5-30 s)")
    t0 = time.perf_counter()
    runner = ShardRunner(
        distribution,
        inputs,
        n_steps=steps,
        criteria=criteria,
        devices=devices,
        shard=n_pad // len(devices),
    )
    compile_time = time.perf_counter() - t0
    say("warm-up run")
    jax.block_until_ready(runner.launch(indices))  # warm-up: first-touch allocations
    times = []
    for i in range(repeats):
        say(f"timed run {i + 1} of {repeats}")
        t0 = time.perf_counter()
        out = runner.launch(indices)
        jax.block_until_ready(out)
        times.append(time.perf_counter() - t0)
    best = min(times)
    success = runner.gather(out)[1][0][:n]
    return {
        "model": model,
        "rollout_steps_per_s": n * steps / best,
        "rollouts_per_s": n / best,
        "run_time_s": best,
        "run_times_s": times,
        "median_run_time_s": statistics.median(times),
        "compile_time_s": compile_time,
        "n": n,
        "steps": steps,
        "dt": dt,
        "dtype": str(np.dtype(dtype)),
        "success_rate": float(success.mean()),
        "devices": len(devices),
        "platform": devices[0].platform,
        "device_kind": devices[0].device_kind,
        "jax_version": jax.__version__,
        "machine": platform.machine(),
    }


def run_comparison(hardware: Hardware, *, repeats: int = 3, **kwargs) -> dict:
    """The ideal loop and ``hardware``'s loop timed in one run, with the ratio of their throughput."""
    ideal = run_benchmark(repeats=repeats, **kwargs)
    realistic = run_benchmark(repeats=repeats, hardware=hardware, **kwargs)
    return {
        "ideal": ideal,
        "realistic": realistic,
        "realistic_over_ideal": realistic["rollout_steps_per_s"] / ideal["rollout_steps_per_s"],
    }


def run_model_comparison(model: str, *, repeats: int = 3, hardware: Hardware | None = None, **kwargs) -> dict:
    """Plant ``model``'s workload and the hoop's timed in one run (each with ``hardware``), with
    the ratio of their rollout-steps/s."""
    other = run_benchmark(repeats=repeats, hardware=hardware, model=model, **kwargs)
    hoop = run_benchmark(repeats=repeats, hardware=hardware, **kwargs)
    return {
        model: other,
        plants.DEFAULT_PLANT: hoop,
        f"{model}_over_{plants.DEFAULT_PLANT}": other["rollout_steps_per_s"] / hoop["rollout_steps_per_s"],
    }
