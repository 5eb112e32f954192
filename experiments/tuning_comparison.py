"""Adam (forward-mode gradients) vs random search vs CMA-ES at equal budget, and the paper's gains.

All three minimize the same training loss (tuning.objective) on the same fixed
batch from the same start (4, 2, 0.5), inside the same feasible
parametrization. The budget is counted in rollout-equivalents: a gradient
iteration costs n_train rollouts times the measured gradient/forward cost
ratio, a loss evaluation n_train. The held-out score (sweep metrics, 40 s,
dt 2.5 ms, the same held-out batch for every method) of each method's best
point is recorded along the way. Writes docs/figures/tuning_comparison.png
and docs/results/tuning_comparison.json.

    python experiments/tuning_comparison.py [--iters 120]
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
import jax.numpy as jnp
import numpy as np

import hoopjax as hj
from tuning.objective import loss, robust_gradient
from tuning.optimize import TuneConfig, held_out_score, make_objective, training_batch, tune
from tuning.search import cma_es, random_search

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iters", type=int, default=120)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    config = TuneConfig(iters=args.iters, seed=args.seed, validate_every=max(1, args.iters // 8))
    nominal = hj.pendulum()
    objective = make_objective(config, nominal)
    param = objective.parametrization
    batch = training_batch(config, 0, nominal)
    u0 = np.asarray(param.inverse(hj.Gains(*config.init)))

    # Measured cost of one gradient relative to one loss evaluation on this batch.
    # The batch is an argument, as in the tuning step (closed over, XLA neither shards it
    # nor runs it at the same speed).
    f_b = jax.jit(lambda u, b: loss(objective, u, b))
    g_b = jax.jit(lambda u, b: robust_gradient(objective, u, b, config.grad).grad)
    f = lambda u: f_b(u, batch)  # noqa: E731
    g = lambda u: g_b(u, batch)  # noqa: E731
    f(u0).block_until_ready(), g(u0).block_until_ready()
    t0 = time.perf_counter()
    for _ in range(3):
        f(u0).block_until_ready()
    t_f = (time.perf_counter() - t0) / 3
    t0 = time.perf_counter()
    for _ in range(3):
        g(u0).block_until_ready()
    ratio = (time.perf_counter() - t0) / 3 / t_f
    per_iter = config.n_train * ratio
    budget = args.iters * per_iter
    evaluations = int(budget // config.n_train)
    print(f"gradient/forward cost {ratio:.2f}; budget {budget:.0f} rollout-equiv.; {evaluations} loss calls")

    curves = {}

    def score(u):
        gains = param(jnp.asarray(u))
        return {
            "gains": {k: float(getattr(gains, k)) for k in ("kp", "kd", "ki")},
            **held_out_score(gains, config),
        }

    adam = tune(config, progress=True)
    # Best so far by training loss, as for the two searches (the last iterate can sit past a cliff).
    curves["adam"] = []
    best_loss = np.inf
    best_u = u0
    for h in adam.history:
        if h["loss"] < best_loss:
            best_loss, best_u = h["loss"], param.inverse(hj.Gains(h["kp"], h["kd"], h["ki"]))
        if "val_success_rate" in h:
            curves["adam"].append({"rollouts": (h["iter"] + 1) * per_iter, **score(best_u)})

    loss_np = lambda u: float(f(jnp.asarray(u, jnp.float32)))  # noqa: E731
    every = max(1, evaluations // 8)
    curves["random_search"] = [
        {"rollouts": n * config.n_train, **score(u)}
        for n, u, _ in random_search(loss_np, u0, evaluations=evaluations, seed=args.seed, report_every=every)
    ]
    curves["cma_es"] = []
    for n, u, _ in cma_es(loss_np, u0, evaluations=evaluations, seed=args.seed):
        if (
            not curves["cma_es"]
            or n - curves["cma_es"][-1]["rollouts"] / config.n_train >= every
            or n >= evaluations
        ):
            curves["cma_es"].append({"rollouts": n * config.n_train, **score(u)})
    paper = held_out_score(hj.Gains(), config)
    start = held_out_score(hj.Gains(*config.init), config)
    result = {"gradient_over_forward_cost": ratio, "budget_rollout_equivalents": budget, "paper": paper,
              "start": start, "curves": curves, "config": {"iters": args.iters, "n_train": config.n_train,
              "n_val": config.n_val, "T_train": config.T_train}}  # fmt: skip
    out = ROOT / "docs" / "results" / "tuning_comparison.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + "\n")
    plot(result)
    for name, curve in curves.items():
        print(name, curve[-1])
    print("paper", paper)
    return 0


def plot(result: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    for key, ax, label in (("val_mean_capped_ise", axes[0], "held-out mean capped ISE (m$^2$ s)"),
                           ("val_success_rate", axes[1], "held-out success rate")):  # fmt: skip
        for name, curve in result["curves"].items():
            ax.plot([c["rollouts"] for c in curve], [c[key] for c in curve], "o-", label=name, ms=4)
        ax.axhline(result["paper"][key], color="k", ls=":", label="paper gains (16, 7, 4)")
        ax.axhline(result["start"][key], color="0.6", ls="--", label="start (4, 2, 0.5)")
        ax.set_xlabel("budget spent (rollout-equivalents)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Gain tuning at equal budget, default box, held-out rollouts", fontsize=10)
    fig.tight_layout()
    path = ROOT / "docs" / "figures" / "tuning_comparison.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
