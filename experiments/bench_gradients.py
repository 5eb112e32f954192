"""Cost of the batch-cost gradient (3 gains) relative to the forward batch rollout.

Times, on the default tuning batch (TuneConfig: 256 box rollouts, 40 s at
dt = 2.5 ms, float32, split over every device):
the loss alone, its forward-mode gradient (jacfwd: 3 tangents through the
scan) and its reverse-mode gradient (checkpointed scan). Target: gradient
<= 3x forward. Writes docs/results/bench_gradients.json.
"""

from __future__ import annotations

import json
import os
import pathlib
import sys
import time

os.environ.setdefault("XLA_FLAGS", f"--xla_force_host_platform_device_count={os.cpu_count() or 1}")

import jax

import hoopjax as hj
from tuning.objective import loss, loss_and_grad
from tuning.optimize import TuneConfig, make_objective, training_batch

OUT = pathlib.Path(__file__).resolve().parent.parent / "docs" / "results" / "bench_gradients.json"


def timed(fn, *args, repeats=3):
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - t0)
    return min(times), first


def main() -> int:
    nominal = hj.pendulum()
    config = TuneConfig()
    objective = make_objective(config, nominal)
    param = objective.parametrization
    batch = training_batch(config, 0, nominal)
    u = param.inverse(hj.Gains(16.0, 7.0, 4.0))
    # The batch is an argument, as in the tuning step: closed over, it would be a constant
    # that XLA neither shards nor runs at the same speed (measured 4x slower per step).
    f = jax.jit(lambda v, b: loss(objective, v, b))
    fwd = jax.jit(lambda v, b: loss_and_grad(objective, v, b, "forward"))
    rev = jax.jit(lambda v, b: loss_and_grad(objective, v, b, "reverse"))
    (t_f, c_f), (t_fw, c_fw), (t_rv, c_rv) = (timed(fn, u, batch) for fn in (f, fwd, rev))
    result = {
        "batch": batch.size,
        "steps": objective.n_steps,
        "devices": jax.device_count(),
        "forward_rollout_s": t_f,
        "forward_mode_gradient_s": t_fw,
        "reverse_mode_gradient_s": t_rv,
        "forward_mode_over_rollout": t_fw / t_f,
        "reverse_mode_over_rollout": t_rv / t_f,
        "first_call_s_including_compile": {"rollout": c_f, "forward": c_fw, "reverse": c_rv},
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
