"""Gradients that survive chaos: clipped vs windowed vs smoothed gradients vs CMA-ES, at equal budget.

Every method minimizes the same training loss (tuning.objective) on the same
fixed batch, from the same start, inside the same feasible parametrization,
with Adam at the same learning rate (CMA-ES: the maintained ``cma`` package).
The budget is counted in rollout-equivalents, each estimator's cost per
iteration measured here as its time over the time of one forward loss
evaluation of the batch (n_train rollouts); the clipped estimator's
``--iters`` iterations set the budget, and every other method gets as many
iterations (or loss evaluations) as that budget buys. Patience is off: each
method spends its whole budget. At eight points along the way the best
iterate so far (lowest training loss) is scored on the same 2048 held-out
rollouts as the paper's gains, paired. Also recorded: the distribution of
per-rollout gradient norms of each estimator at the start and at the paper's gains.

Writes docs/results/gradient_remedies.json and docs/figures/gradient_remedies.png.

    python experiments/gradient_remedies.py [--spread 0.2] [--scenario fixed_point] [--iters 120]
"""

from __future__ import annotations

import argparse
import dataclasses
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
from tuning.gradients import GradientEstimator, estimator_for
from tuning.objective import loss, per_rollout_jacobian
from tuning.optimize import (
    TuneConfig,
    held_out,
    make_objective,
    paired_difference,
    score,
    training_batch,
    tune,
)
from tuning.search import cma_es

ROOT = pathlib.Path(__file__).resolve().parent.parent
METHODS = ("clipped", "windowed", "smoothed")


def _timed(fn, *args, repeats=3):
    jax.block_until_ready(fn(*args))
    t0 = time.perf_counter()
    for _ in range(repeats):
        jax.block_until_ready(fn(*args))
    return (time.perf_counter() - t0) / repeats


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iters", type=int, default=120, help="iterations of the clipped estimator (the budget)")
    ap.add_argument("--spread", type=float, default=0.2)
    ap.add_argument("--scenario", default="fixed_point")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--init", default="4,2,0.5")
    ap.add_argument("--tag", default="", help="suffix of the output names")
    ap.add_argument("--n-train", type=int, default=256)
    ap.add_argument("--n-val", type=int, default=2048)
    ap.add_argument("--T", type=float, default=40.0, help="training and held-out horizon, s")
    ap.add_argument("--replot", action="store_true", help="redraw the figure from the JSON")
    args = ap.parse_args(argv)
    name = f"gradient_remedies{args.tag}"
    if args.replot:
        plot(json.loads((ROOT / "docs" / "results" / f"{name}.json").read_text()),
             ROOT / "docs" / "figures" / f"{name}.png")  # fmt: skip
        return 0
    init = tuple(float(x) for x in args.init.split(","))
    base = TuneConfig(init=init, seed=args.seed, spread=args.spread, scenario=args.scenario, patience=0,
                      iters=args.iters, validate_every=10**6, n_train=args.n_train, n_val=args.n_val,
                      T_train=args.T, T_val=args.T)  # fmt: skip
    nominal = hj.pendulum()
    objective = make_objective(base, nominal)
    param = objective.parametrization
    batch = training_batch(base, 0, nominal)
    u0 = param.inverse(hj.Gains(*init))
    u_paper = param.inverse(hj.Gains())
    key = jax.random.key(0)

    # Each estimator's cost per iteration, relative to one forward loss evaluation of the batch.
    f = jax.jit(lambda u, b: loss(objective, u, b))
    t_forward = _timed(f, u0, batch)
    cost, tails = {}, {}
    for kind in METHODS:
        est = estimator_for(dataclasses.replace(base, gradient=kind))
        g = jax.jit(lambda u, b, k, est=est: est(objective, u, b, k))
        cost[kind] = _timed(g, u0, batch, key) / t_forward
        # Per-rollout gradient norms, at the start and at the paper's gains.
        tails[kind] = {name: _norms(objective, est, u, batch, key)
                       for name, u in (("start", u0), ("paper", u_paper))}  # fmt: skip
        print(f"{kind}: {cost[kind]:.2f} forward evaluations per iteration; norms {tails[kind]['paper']}")
    budget = args.iters * base.n_train * cost["clipped"]
    # The objective itself on the held-out plants (the sweep's held-out draw, as a batch).
    val_batch = held_out_batch(base, nominal)
    paper_run = held_out(hj.Gains(), base, nominal)
    paper = {**score(paper_run), "val_objective": float(f(u_paper, val_batch))}
    scores: dict = {}

    def scored(u):
        gains = param(jnp.asarray(u))
        k = tuple(round(float(getattr(gains, n)), 9) for n in ("kp", "kd", "ki"))
        if k not in scores:
            run = held_out(gains, base, nominal)
            scores[k] = {"gains": dict(zip(("kp", "kd", "ki"), k, strict=True)), **score(run),
                         "val_objective": float(f(jnp.asarray(u, jnp.float32), val_batch)),
                         "minus_paper": paired_difference(run, paper_run)}  # fmt: skip
        return scores[k]

    curves, walls = {}, {}
    for kind in METHODS:
        iters = max(1, round(budget / (base.n_train * cost[kind])))
        config = dataclasses.replace(base, gradient=kind, iters=iters)
        t0 = time.perf_counter()
        result = tune(config, progress=True, nominal=nominal)
        walls[kind] = time.perf_counter() - t0
        curves[kind] = _best_so_far_curve(result.history, param, scored, base.n_train * cost[kind])
        print(kind, iters, "iterations", curves[kind][-1])
    evaluations = int(budget // base.n_train)
    t0 = time.perf_counter()
    loss_np = lambda u: float(f(jnp.asarray(u, jnp.float32), batch))  # noqa: E731
    checkpoints = set(np.linspace(evaluations / 8, evaluations, 8).astype(int))
    curves["cma_es"], marks = [], sorted(checkpoints)
    for n, u, _ in cma_es(loss_np, np.asarray(u0), evaluations=evaluations, seed=args.seed):
        while marks and n >= marks[0]:
            marks.pop(0)
            curves["cma_es"].append({"rollouts": n * base.n_train, **scored(u)})
    walls["cma_es"] = time.perf_counter() - t0
    print("cma_es", curves["cma_es"][-1])
    result = {
        "problem": {"spread": args.spread, "scenario": args.scenario, "init": init, "n_train": base.n_train,
                    "n_val": base.n_val, "T_train": base.T_train, "seed": args.seed},
        "estimators": {k: dataclasses.asdict(estimator_for(dataclasses.replace(base, gradient=k)))
                       for k in METHODS},
        "forward_evaluations_per_iteration": cost,
        "budget_rollout_equivalents": budget,
        "per_rollout_gradient_norms": tails,
        "wall_time_s": walls,
        "paper": paper,
        "curves": curves,
    }  # fmt: skip
    out = ROOT / "docs" / "results" / f"{name}.json"
    out.write_text(json.dumps(result, indent=1) + "\n")
    plot(result, ROOT / "docs" / "figures" / f"{name}.png")
    return 0


def held_out_batch(config, nominal):
    """The held-out score's plants and noise keys as a training batch (the sweep draws them alike)."""
    from tuning.objective import default_training_distribution, draw_batch
    from tuning.problem import VALIDATION_SEED_OFFSET

    distribution = default_training_distribution(nominal, config.spread, config.beta_deg)
    return draw_batch(distribution, config.n_val, seed=config.seed + VALIDATION_SEED_OFFSET)


def _norms(objective, est: GradientEstimator, u, batch, key) -> dict:
    """Quantiles of the per-rollout gradient norms of an estimator (before any clipping)."""
    if est.kind == "smoothed":
        n = batch.size
        eps = jax.random.normal(key, (n, 3), batch.dtype)
        from tuning.objective import rollout_cost

        c = jax.jit(jax.vmap(lambda v, s, k: rollout_cost(objective, v, s, key=k)[0]))
        plus = c(u + est.sigma * eps, batch.cases, batch.keys)
        minus = c(u - est.sigma * eps, batch.cases, batch.keys)
        norms = np.abs(np.asarray((plus - minus) / (2 * est.sigma)))[:, None] * np.linalg.norm(eps, axis=1)
        norms = norms[:, 0]
    else:
        window = est.window if est.kind == "windowed" else 0.0
        cut = dataclasses.replace(objective, gradient_window=window)
        _, jac = jax.jit(lambda v: per_rollout_jacobian(cut, v, batch, est.mode))(u)
        norms = np.linalg.norm(np.asarray(jac, float), axis=1)
    finite = norms[np.isfinite(norms) & (norms > 0)]
    q = lambda p: float(np.quantile(finite, p)) if finite.size else None  # noqa: E731
    return {"median": q(0.5), "p90": q(0.9), "p99": q(0.99), "max": q(1.0),
            "non_finite": int(np.sum(~np.isfinite(norms))), "zero": int(np.sum(norms == 0))}  # fmt: skip


def _best_so_far_curve(history, param, scored, per_iteration):
    """Held-out scores of the best iterate so far (by training loss) at eight points of the run."""
    best_loss, best_u, curve = np.inf, None, []
    marks = set(np.linspace(len(history) / 8, len(history), 8).astype(int))
    for i, row in enumerate(history, start=1):
        if row["loss"] < best_loss:
            best_loss = row["loss"]
            best_u = param.inverse(hj.Gains(row["kp"], row["kd"], row["ki"]))
        if i in marks:
            curve.append({"rollouts": i * per_iteration, "iterations": i, "training_loss": best_loss,
                          **scored(best_u)})  # fmt: skip
    return curve


def plot(result: dict, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(19, 4))
    labels = {"clipped": "clipped (full horizon)", "windowed": "windowed (5 s), clipped",
              "smoothed": "smoothed (antithetic)", "cma_es": "CMA-ES"}  # fmt: skip
    for key, ax, label in (("val_objective", axes[0], "held-out objective (mean cost)"),
                           ("val_mean_capped_ise", axes[1], "held-out mean capped ISE (m$^2$ s)"),
                           ("val_success_rate", axes[2], "held-out success rate")):  # fmt: skip
        for name, curve in result["curves"].items():
            x = [c["rollouts"] for c in curve]
            y = [c[key] for c in curve]
            se = [c.get(f"{key}_se") or 0.0 for c in curve]
            ax.errorbar(x, y, yerr=se, fmt="o-", ms=4, capsize=2, label=labels[name])
        ax.axhline(result["paper"][key], color="k", ls=":", label="paper gains (16, 7, 4)")
        ax.set_xlabel("budget spent (rollout-equivalents)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    ax = axes[3]
    tails = result["per_rollout_gradient_norms"]
    for i, (name, t) in enumerate(tails.items()):
        for j, where in enumerate(("start", "paper")):
            q = t[where]
            x = i * 3 + j
            ax.semilogy([x, x], [q["median"], q["max"]], color=f"C{i}", lw=1)
            ax.semilogy([x], [q["median"]], "o", color=f"C{i}", label=labels[name] if j == 0 else None)
            ax.semilogy([x], [q["p90"]], "s", color=f"C{i}", mfc="none")
            ax.semilogy([x], [q["max"]], "^", color=f"C{i}")
    ax.set_xticks([i * 3 + j for i in range(len(tails)) for j in range(2)],
                  ["start", "paper"] * len(tails), fontsize=8)  # fmt: skip
    ax.set_ylabel("per-rollout gradient norm (o median, □ p90, ▲ max)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    p = result["problem"]
    fig.suptitle(f"Gradient estimators at equal budget: ±{p['spread']:.0%} box, {p['scenario']}, "
                 f"start {p['init']}, {p['n_val']} held-out rollouts", fontsize=10)  # fmt: skip
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
