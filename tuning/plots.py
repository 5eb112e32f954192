"""Plots of a tuning run: training loss, gains, and held-out score against iterations."""

from __future__ import annotations


def plot_history(history: list, files, paper: dict | None = None) -> None:
    """``tuning.png`` into ``files`` (a :class:`hoopjax.utils.ResultFiles`)."""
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
    for key in ("kp", "kd", "ki"):
        axes[1].plot(it, [h[key] for h in history], label=key)
    for ax in axes[:2]:
        ax.axvline(it[best], color="0.5", lw=0.8, ls="--")
    axes[1].set_yscale("log")
    axes[1].legend()
    axes[1].set_title("gains (every iterate feasible)")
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
            ax.axhline(paper["val_mean_capped_ise"], color="tab:blue", ls=":", label="paper: capped ISE")
            ax2.axhline(paper["val_success_rate"], color="tab:green", ls=":", label="paper: success")
        ax.set_ylabel("mean capped ISE (m$^2$ s)")
        ax2.set_ylabel("success rate")
        ax.legend(loc="upper left", fontsize=8)
        ax2.legend(loc="upper right", fontsize=8)
        ax.set_title("held-out score")
    for ax in axes:
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    files.savefig(fig, "tuning.png", dpi=120)
    plt.close(fig)
