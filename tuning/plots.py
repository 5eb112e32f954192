"""Plots of a tuning run: training loss, gains, and held-out score against iterations."""

from __future__ import annotations

import re


def plot_history(
    history: list, files, paper: dict | None = None, names=("kp", "kd", "ki"), baseline: str = "paper"
) -> None:
    """``tuning.png`` into ``files`` (a :class:`hoopjax.utils.ResultFiles`): the loss, the tuned
    parameters ``names`` (the PID's gains, or the LQI's weights) and the held-out score against
    the ``baseline``'s (``paper``: its scores)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    it = [h["iter"] for h in history]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    losses = [h["loss"] for h in history]
    axes[0].plot(it, losses)
    best = min(range(len(losses)), key=losses.__getitem__)
    axes[0].plot([it[best]], [losses[best]], "k*", ms=10, label=f"reported: iteration {it[best]}")
    axes[0].legend(fontsize=8)
    axes[0].set_title("training loss (mean cost)")
    for key in names:
        axes[1].plot(it, [h[key] for h in history], label=key)
    for ax in axes[:2]:
        ax.axvline(it[best], color="0.5", lw=0.8, ls="--")
    axes[1].set_yscale("log")
    axes[1].legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=3, fontsize=8)
    axes[1].set_title("gains (every iterate feasible)" if tuple(names) == ("kp", "kd", "ki") else "weights")
    val = [h for h in history if "val_mean_capped_ise" in h]
    if val:
        ax = axes[2]
        ax.plot(
            [h["iter"] for h in val], [h["val_mean_capped_ise"] for h in val], "o-", label="tuned: capped ISE"
        )
        ax2 = ax.twinx()
        ax2.plot([h["iter"] for h in val], [h["val_success_rate"] for h in val], "s--", color="tab:green",
                 label="tuned: success")  # fmt: skip
        if paper:
            ax.axhline(
                paper["val_mean_capped_ise"], color="tab:blue", ls=":", label=f"{baseline}: capped ISE"
            )
            ax2.axhline(paper["val_success_rate"], color="tab:green", ls=":", label=f"{baseline}: success")
        ax.set_ylabel("mean capped ISE (m$^2$ s)")
        ax2.set_ylabel("success rate")
        # One legend for both axes, below the panel: inside, it covered the curves.
        handles = [*ax.get_legend_handles_labels()[0], *ax2.get_legend_handles_labels()[0]]
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2, fontsize=8)
        ax.set_title("held-out score")
    for ax in axes:
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    files.savefig(fig, "tuning.png", dpi=120, bbox_inches="tight")
    plt.close(fig)


def plot_falsification(result, files, problem, gains, seed: int) -> None:
    """``worst.png``: the best value of the target found against rollouts spent (each search and
    random sampling at the same budget), and the trajectory of the worst plant (a failing one
    where one was found) of the :class:`~tuning.problem.TuningProblem` ``problem``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from tuning.falsify import worst_scenario

    config, plant = problem.config, problem.plant
    fig, (ax, ax_o, ax_w) = plt.subplots(1, 3, figsize=(14, 3.8))
    labels = {
        "gradient": "gradient ascent (best of the starts)",
        "cmaes": "CMA-ES",
        "random": "random sampling",
    }
    for method, record in result.searches.items():
        curve = np.asarray(record["progress"], float).reshape(-1, 2)
        ax.plot(curve[:, 0], curve[:, 1], "o-" if method == "gradient" else "-", ms=3, label=labels[method])
    if result.target == "margin":
        ax.axhline(0.0, color="k", lw=0.8, ls="--", label="failure (margin > 0)")
    ax.set_xscale("log")
    ax.set_xlabel("rollouts spent")
    ax.set_ylabel(f"highest {result.target} found")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    worst = result.failures[0] if result.failures else result.worst[0]
    tr = worst_scenario(worst, gains, config, problem.nominal, problem.hardware, problem.model).run(seed=seed)
    label = "failing plant" if result.failures else "worst plant"
    plant.plots.draw_tracking(ax_o, ax_w, plant.scenarios.to_npz_dict(tr), label)
    for a in (ax_o, ax_w):
        a.set_xlabel("t (s)")
        a.grid(alpha=0.3)
    p = worst["plant"]
    scaled = ", ".join(f"{name} {p[name]:.3g}" for name in plant.defaults.SCALED_FIELDS)
    angles = ", ".join(f"{name} {worst[name + '_deg']:.3g} deg" for name in plant.defaults.INCLINE_DEG)
    ax_o.set_title(f"{scaled}\n{angles}", fontsize=8)
    ax_w.set_title(f"ISE {worst['ise']:.3g} m$^2$ s, margin {worst['margin']:.3g}"
                   + (f"\n({worst['status_message']})" if worst["diverged"] else ""), fontsize=8)  # fmt: skip
    found = "a failing plant" if result.failures else "no failure found; the worst plant"
    title = (
        f"falsification of gains ({gains.kp:g}, {gains.kd:g}, {gains.ki:g}) over the ±{config.spread:g} box"
    )
    fig.suptitle(f"{title}, {incline_text(plant.defaults, config.beta_deg)}: {found}", fontsize=10)
    fig.tight_layout()
    files.savefig(fig, "worst.png", dpi=120)
    plt.close(fig)


def plot_front(points: list, paper: dict, files, baselines: dict | None = None) -> None:
    """``front.png``: held-out success against mean capped ISE and against p95 peak torque, for each
    weighting of the front, for the paper's gains and for ``baselines`` (name -> held-out point of
    a derivative-free search, e.g. random search and CMA-ES)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    factors = [p["weights"]["factor"] for p in points]
    for ax, key, label in ((axes[0], "val_mean_capped_ise", "mean capped ISE (m$^2$ s)"),
                           (axes[1], "val_max_abs_tau_p95", "p95 peak torque (N m)")):  # fmt: skip
        xs = [p[key] for p in points]
        ax.plot(xs, [p["val_success_rate"] for p in points], "-", color="0.7", zorder=0)
        sc = ax.scatter(xs, [p["val_success_rate"] for p in points], c=factors, cmap="viridis", norm="log",
                        label="front (colour: success-weight factor)")  # fmt: skip
        ax.plot([paper[key]], [paper["val_success_rate"]], "r*", ms=14, label="paper (16, 7, 4)")
        for (name, point), marker in zip((baselines or {}).items(), "DPXv", strict=False):
            ax.plot([point[key]], [point["val_success_rate"]], marker, ms=9, mfc="none", mew=1.5,
                    label=f"{name.replace('_', ' ')} ({point['evaluations']} loss evaluations)")  # fmt: skip
        ax.set_xlabel(label)
        ax.set_ylabel("held-out success rate")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.colorbar(sc, ax=axes[1], label="success-weight factor")
    fig.suptitle("trade-off front: one batched run, scored on the held-out rollouts", fontsize=10)
    fig.tight_layout()
    files.savefig(fig, "front.png", dpi=120)
    plt.close(fig)


def plot_adversarial(rounds: list, held: dict, files) -> None:
    """``adversarial.png``: the searched worst cost at each round's start (and after the last), and
    the held-out mean capped ISE and searched worst cost of each gain set in ``held``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    worst = [r["searched_worst_cost_before"] for r in rounds] + [rounds[-1]["searched_worst_cost_after"]]
    axes[0].plot(range(len(worst)), worst, "o-", label="worst plant found")
    axes[0].plot(range(len(rounds)), [r["pool_mean_cost"] for r in rounds], "s--", label="pool mean")
    axes[0].set_xticks(range(len(worst)))
    axes[0].set_xlabel("round (search before its tuning)")
    axes[0].set_ylabel("cost (training objective)")
    axes[0].set_title("min-max rounds")
    axes[0].legend(fontsize=8)
    names = list(held)
    for ax, key, label in ((axes[1], "val_mean_capped_ise", "held-out mean capped ISE (m$^2$ s)"),
                           (axes[2], "worst_case_cost", "worst cost found, fresh search")):  # fmt: skip
        values = [held[n][key] for n in names]
        errors = [held[n].get(f"{key}_se") or 0.0 for n in names]
        bars = ax.bar(
            range(len(names)), values, yerr=errors, color=["C0", "C1", "C3"][: len(names)], capsize=3
        )
        ax.bar_label(bars, labels=[f"{v:.4g}" for v in values], fontsize=8, label_type="center", color="w")
        ax.set_xticks(range(len(names)), [n.replace("_", " ") for n in names], fontsize=8)
        ax.set_title(label, fontsize=9)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    files.savefig(fig, "adversarial.png", dpi=120)
    plt.close(fig)


def incline_text(defaults, beta_deg: float) -> str:
    """The box's incline as a title gives it: the plant's ``SWEEP_INCLINE`` with its bound."""
    return re.sub(r"\bB\b", f"{beta_deg:g}", defaults.SWEEP_INCLINE)


def plot_probability(estimates: dict, files, problem, gains) -> None:
    """``probability.png``: each method's estimate of P(fail) with its 95 % interval, and the
    cross-entropy levels (the margin threshold each level reached, failures among its points)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, (ax, ax_l) = plt.subplots(1, 2, figsize=(11, 3.8))
    names = {"monte_carlo": "Monte Carlo", "cross_entropy": "cross entropy"}
    for i, e in enumerate(estimates["estimates"]):
        label = f"{names[e.method]}\n{e.rollouts} rollouts"
        if e.ci95 is None:
            text = (
                "no failure met"
                if e.estimate is None
                else f"{e.estimate:.2g}: too few failures for an interval"
            )
            ax.annotate(text, (i, 0.5), xycoords=("data", "axes fraction"), ha="center", fontsize=8)
            continue
        lo, hi = e.ci95
        value = max(e.estimate, lo)
        if e.estimate > 0:
            ax.errorbar([i], [value], yerr=[[value - lo], [hi - value]], fmt="o", capsize=6, label=label)
        else:  # an upper bound only
            ax.errorbar([i], [hi], yerr=[[0.0], [0.0]], fmt="v", capsize=6, label=label + " (upper bound)")
    ax.set_xticks(range(len(estimates["estimates"])))
    ax.set_xticklabels([names[e.method] for e in estimates["estimates"]])
    ax.set_xlim(-0.6, len(estimates["estimates"]) - 0.4)
    ax.set_yscale("log")
    ax.set_ylabel("P(fail), 95 % interval")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    levels = estimates["levels"]
    if levels:
        k = np.arange(1, len(levels) + 1)
        ax_l.plot(k, [lv.threshold for lv in levels], "o-", label="margin threshold of the level")
        ax_l.axhline(0.0, color="k", lw=0.8, ls="--", label="failure (margin > 0)")
        ax_l.set_xlabel("cross-entropy level")
        ax_l.set_ylabel("margin")
        ax_l.set_xticks(k)
        twin = ax_l.twinx()
        twin.bar(
            k, [lv.failures for lv in levels], alpha=0.25, color="tab:red", label="failures among its points"
        )
        twin.set_ylabel("failures among the level's points")
        lines = ax_l.get_legend_handles_labels()
        bars = twin.get_legend_handles_labels()
        ax_l.legend(lines[0] + bars[0], lines[1] + bars[1], fontsize=8, loc="lower right")
        ax_l.grid(alpha=0.3)
    else:
        ax_l.axis("off")
    config = problem.config
    title = f"P(fail) of gains ({gains.kp:g}, {gains.kd:g}, {gains.ki:g}) over the ±{config.spread:g} box"
    incline = incline_text(problem.plant.defaults, config.beta_deg)
    fig.suptitle(f"{title}, {incline}, T = {config.T_train:g} s", fontsize=10)
    fig.tight_layout()
    files.savefig(fig, "probability.png", dpi=120)
