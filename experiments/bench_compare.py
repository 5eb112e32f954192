"""Throughput of the standard workload: hoopjax against NumPy, scipy and numba, in one run.

Standard workload (hoopjax bench): 10,000 closed-loop rollouts, plants x
U[0.9, 1.1], beta ~ U[-0.1, 0.1] rad, gains (16, 7, 4), fixed point, 4,000
RK4 steps of 0.01 s. Every method simulates the same sampled plants; the
slow ones run a subset and report rollout-steps per second. Writes
docs/results/bench_compare.json.

    python experiments/bench_compare.py [--scipy-rollouts 10] [--numpy-steps 400]
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys
import time

os.environ.setdefault("XLA_FLAGS", f"--xla_force_host_platform_device_count={os.cpu_count() or 1}")

import jax
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
import baselines

import hoopjax as hj
from hoopjax.bench import STANDARD, run_benchmark, standard_distribution
from hoopjax.model import PARAM_FIELDS

OUT = pathlib.Path(__file__).resolve().parent.parent / "docs" / "results" / "bench_compare.json"


def standard_samples(n: int) -> tuple[dict, np.ndarray]:
    """The standard workload's plants and inclines, drawn exactly as hoopjax draws them."""
    dist = standard_distribution()
    key = jax.random.key(0)
    sample = jax.vmap(lambda i: dist.draw(key, i))(np.arange(n))
    params = {name: np.asarray(getattr(sample.plant, name), float) for name in PARAM_FIELDS}
    params["beta"] = np.asarray(sample.beta, float)
    table = np.stack([params[k] for k in (*PARAM_FIELDS, "beta")], axis=1)
    return params, table


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scipy-rollouts", type=int, default=10)
    ap.add_argument("--numpy-steps", type=int, default=400)
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args(argv)
    n, steps, dt = STANDARD["n"], STANDARD["steps"], STANDARD["dt"]
    nominal = hj.pendulum()
    nominal_tuple = tuple(float(getattr(nominal, k)) for k in PARAM_FIELDS)
    gains = (16.0, 7.0, 4.0)
    x0 = tuple(float(v) for v in hj.PAPER_INITIAL_STATE)
    params, table = standard_samples(n)
    results = {"workload": dict(STANDARD), "cpu_count": os.cpu_count()}

    print("hoopjax float32 ...", flush=True)
    results["hoopjax_float32"] = run_benchmark()
    jax.config.update("jax_enable_x64", True)
    print("hoopjax float64 ...", flush=True)
    results["hoopjax_float64"] = run_benchmark(dtype="float64")

    print(f"numpy vectorized ({args.numpy_steps} steps) ...", flush=True)
    t0 = time.perf_counter()
    baselines.rk4_numpy(params, x0, dt, args.numpy_steps, nominal_tuple, gains)
    t_np = time.perf_counter() - t0
    results["numpy_vectorized"] = {
        "rollout_steps_per_s": n * args.numpy_steps / t_np,
        "n": n,
        "steps": args.numpy_steps,
    }

    print(f"scipy solve_ivp RK45 per rollout ({args.scipy_rollouts} rollouts) ...", flush=True)
    t0 = time.perf_counter()
    nfev = 0
    for row in table[: args.scipy_rollouts]:
        _, f = baselines.solve_ivp_one(row, x0, steps * dt, nominal_tuple, gains)
        nfev += f
    t_sp = time.perf_counter() - t0
    results["scipy_solve_ivp"] = {
        "rollout_steps_per_s": args.scipy_rollouts * steps / t_sp,
        "seconds_per_rollout": t_sp / args.scipy_rollouts,
        "mean_rhs_evaluations": nfev / args.scipy_rollouts,
        "method": "RK45 rtol=1e-6 atol=1e-9",
    }

    kernel = baselines.make_numba_kernel()
    if kernel is not None:
        import numba

        print(f"numba parallel kernel, float64, {numba.get_num_threads()} threads ...", flush=True)
        out = np.empty((n, 5))
        nom, g = np.array(nominal_tuple), np.array(gains)
        t0 = time.perf_counter()
        kernel(table[:64], np.array(x0), dt, 10, nom, g, 1.0, out[:64])
        compile_time = time.perf_counter() - t0
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            kernel(table, np.array(x0), dt, steps, nom, g, 1.0, out)
            times.append(time.perf_counter() - t0)
        results["numba_parallel_float64"] = {
            "rollout_steps_per_s": n * steps / min(times),
            "run_times_s": times,
            "compile_time_s": compile_time,
            "threads": numba.get_num_threads(),
        }
        # Same closed loop? Compare 200 rollouts with hoopjax in float64, after 1 s and after
        # the full 40 s (where a few chaotic rollouts amplify round-off differences).
        short = np.empty((200, 5))
        kernel(table[:200], np.array(x0), dt, 100, nom, g, 1.0, short)
        diff_short = np.abs(_hoopjax_final_states(table[:200], x0, dt, 100) - short)
        diff_long = np.abs(_hoopjax_final_states(table[:200], x0, dt, steps) - out[:200])
        results["numba_vs_hoopjax_float64"] = {
            "max_abs_state_difference_after_100_steps": float(diff_short.max()),
            "median_abs_state_difference_after_4000_steps": float(np.median(diff_long)),
            "max_abs_state_difference_after_4000_steps": float(diff_long.max()),
        }

    base = results["hoopjax_float32"]["rollout_steps_per_s"]
    results["ratios_hoopjax_float32_over"] = {
        key: base / value["rollout_steps_per_s"]
        for key, value in results.items()
        if isinstance(value, dict) and "rollout_steps_per_s" in value and key != "hoopjax_float32"
    }
    out_path = pathlib.Path(args.out)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    out_path.write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps(results["ratios_hoopjax_float32_over"], indent=2))
    print(f"wrote {out_path}")
    return 0


def _hoopjax_final_states(table, x0, dt, steps):
    import jax.numpy as jnp

    from hoopjax.simulation import State, closed_loop, rollout

    nominal = hj.pendulum()
    f64 = lambda v: jnp.asarray(v, jnp.float64)  # noqa: E731

    def one(row):
        plant = nominal.replace(**{k: row[i] for i, k in enumerate(PARAM_FIELDS)})
        system = closed_loop(
            plant, jax.tree_util.tree_map(f64, hj.Controller()), hj.fixed_point(f64(1.0)), row[7]
        )
        x = State(*(f64(v) for v in x0))
        traj, _ = rollout(system, x, f64(dt), steps, record=True)
        return jnp.stack([s[-1] for s in traj.states])

    return np.asarray(jax.jit(jax.vmap(one))(jnp.asarray(table, jnp.float64)))


if __name__ == "__main__":
    sys.exit(main())
