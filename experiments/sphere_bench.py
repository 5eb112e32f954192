"""The sphere's throughput: hoopjax against the hoop's in one run and against a numba kernel of the
same closed loop (``experiments/sphere_baselines.py``), on the same sampled plants.

Workload (``hoopjax bench --model sphere``'s, smaller): N rollouts of the sphere's box at +-10 % of
its nominal masses and inertias, slopes U[0, 0.1] rad rising in any direction, from rest 3 m from
the origin, the paper's gains, S RK4 steps of 0.01 s; the hoop's standard workload with the same N
and S. hoopjax in float32 (and float64), numba in float64 (its parallel kernel, one thread per
core). The machine's speed drifts by a third between minutes, so the sphere, the hoop and the
kernel are timed in turn, ``--rounds`` times, and each round gives its own ratios (their median is
reported beside every round's). Checks that the kernel is the same loop: after 100 steps its
states equal hoopjax's float64 ones. Writes ``docs/results/sphere_bench.json``.

    python experiments/sphere_bench.py [--n 4096] [--steps 1000] [--rounds 3]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pathlib
import sys
import time

os.environ.setdefault("XLA_FLAGS", f"--xla_force_host_platform_device_count={os.cpu_count() or 1}")

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
import sphere_baselines

from hoopjax.bench import STANDARD, run_benchmark
from hoopjax.core import ClosedLoop, rollout
from hoopjax.plants.sphere import PARAM_FIELDS, distributions, scenarios

OUT = pathlib.Path(__file__).resolve().parent.parent / "docs" / "results" / "sphere_bench.json"


def samples(n: int):
    """The workload's boxes' samples as hoopjax draws them, and as the kernel's parameter table."""
    box = distributions.box(STANDARD["spread"], math.degrees(STANDARD["beta"]))
    key = jax.random.key(0)
    sample = jax.vmap(lambda i: box.draw(key, i, jnp.float64))(np.arange(n))
    table = np.stack([np.asarray(getattr(sample.plant, k), float) for k in PARAM_FIELDS]
                     + [np.asarray(sample.beta, float), np.asarray(sample.psi, float)], axis=1)  # fmt: skip
    return box, sample, table


def hoopjax_states(box, sample, n: int, dt: float, steps: int) -> np.ndarray:
    """hoopjax's float64 states after ``steps`` steps, as the kernel lays them out (no integral)."""
    controller = jax.tree_util.tree_map(jnp.float64, box.nominal_controller())

    def one(s):
        case = box.case(s)
        system = ClosedLoop(plant=case.plant, controller=controller, reference=box.reference())
        x = rollout(system, case.x0, dt, steps)[0].states
        return jnp.concatenate([x.p[-1], x.q_s[-1], x.q_a[-1], x.omega_s[-1], x.omega_a[-1]])

    return np.asarray(jax.jit(jax.vmap(one))(jax.tree_util.tree_map(lambda a: a[:n], sample)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4096)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    if min(args.n, args.steps, args.rounds) < 1:
        ap.error("--n, --steps and --rounds must be positive")
    n, steps, dt = args.n, args.steps, STANDARD["dt"]
    results = {"workload": {"n": n, "steps": steps, "dt": dt}, "cpu_count": os.cpu_count()}
    common = dict(n=n, steps=steps, repeats=1)
    with jax.enable_x64(True):  # the kernel's table in float64
        box, sample, table = samples(n)
    kernel = sphere_baselines.make_numba_kernel()
    if kernel is not None:
        import numba

        nominal = np.array([float(getattr(box.nominal, k)) for k in PARAM_FIELDS])
        gains = np.array([16.0, 7.0, 4.0])
        x0 = np.concatenate([np.ravel(np.asarray(v, float)) for v in scenarios.at_rest(box.x0_position)]
                            + [np.zeros(3)])  # fmt: skip
        out = np.empty((n, sphere_baselines.N_STATE))
        t0 = time.perf_counter()
        kernel(table[:8], nominal, gains, x0, dt, 2, out[:8])
        results["numba_compile_time_s"] = time.perf_counter() - t0
        results["numba_threads"] = numba.get_num_threads()

    rounds = []
    for r in range(args.rounds):
        print(f"round {r + 1} of {args.rounds}: sphere, hoop (hoopjax float32), numba kernel ...", flush=True)
        entry = {
            "sphere_hoopjax_float32": run_benchmark(model="sphere", **common),
            "hoop_hoopjax_float32": run_benchmark(**common),
        }
        if kernel is not None:
            t0 = time.perf_counter()
            kernel(table, nominal, gains, x0, dt, steps, out)
            entry["sphere_numba_float64"] = {"rollout_steps_per_s": n * steps / (time.perf_counter() - t0)}
        sphere = entry["sphere_hoopjax_float32"]["rollout_steps_per_s"]
        entry["sphere_hoopjax_float32_over"] = {
            key: sphere / value["rollout_steps_per_s"]
            for key, value in entry.items()
            if key != "sphere_hoopjax_float32"
        }
        print(json.dumps(entry["sphere_hoopjax_float32_over"]), flush=True)
        rounds.append(entry)
    results["rounds"] = rounds
    results["median_sphere_hoopjax_float32_over"] = {
        key: float(np.median([entry["sphere_hoopjax_float32_over"][key] for entry in rounds]))
        for key in rounds[0]["sphere_hoopjax_float32_over"]
    }
    jax.config.update("jax_enable_x64", True)
    print("hoopjax sphere float64 ...", flush=True)
    results["sphere_hoopjax_float64"] = run_benchmark(model="sphere", dtype="float64", **common)
    if kernel is not None:
        short = np.empty((64, sphere_baselines.N_STATE))
        kernel(table[:64], nominal, gains, x0, dt, 100, short)
        difference = np.abs(hoopjax_states(box, sample, 64, dt, 100) - short[:, :16])
        results["numba_vs_hoopjax_float64"] = {
            "rollouts": 64,
            "steps": 100,
            "max_abs_state_difference": float(difference.max()),
        }
        print(results["numba_vs_hoopjax_float64"], flush=True)

    OUT.write_text(json.dumps(results, indent=2) + "\n")
    print("median over rounds:", json.dumps(results["median_sphere_hoopjax_float32_over"], indent=2))
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
