"""Robustness of the paper's gains: where the controller holds and where it breaks.

1. Success rate and median ISE over a grid of incline beta x uncertainty
   amplitude s (masses and inertias x U[1 - s, 1 + s]), as heat maps.
2. Success rate against s, with beta ~ U[-20, 20] deg (the cells |beta| <= 20).
3. Which parameters drive failure: failure rate against each sampled factor
   over the default box, and the rank correlation of each with failure.

Writes PNGs to docs/figures/ and numbers to docs/results/robustness.json.

    python experiments/robustness.py [--per-cell 512] [--n-box 20000]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import pathlib
import sys

os.environ.setdefault("XLA_FLAGS", f"--xla_force_host_platform_device_count={os.cpu_count() or 1}")

import jax
import jax.numpy as jnp
import numpy as np

from hoopjax.model import PARAM_FIELDS, SCALED_FIELDS, PlantParams, pendulum
from hoopjax.plants.hoop.distributions import HoopDistribution, Sample
from hoopjax.simulation import PAPER_INITIAL_STATE, State
from hoopjax.sweeps import sweep

ROOT = pathlib.Path(__file__).resolve().parent.parent
FIGURES, RESULTS = ROOT / "docs" / "figures", ROOT / "docs" / "results"
BETAS_DEG = tuple(range(-30, 31, 5))
SPREADS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6)


@dataclasses.dataclass(frozen=True)
class StratifiedBox(HoopDistribution):
    """``per_cell`` box draws for each (spread, beta) cell; index -> (cell, draw)."""

    betas: tuple
    spreads: tuple
    per_cell: int
    nominal: PlantParams = pendulum()
    x0: State = PAPER_INITIAL_STATE

    @property
    def size(self) -> int:
        return len(self.betas) * len(self.spreads) * self.per_cell

    def draw(self, key, index, dtype=jnp.float32) -> Sample:
        cell = index // self.per_cell
        beta = jnp.asarray(self.betas, dtype)[cell % len(self.betas)]
        spread = jnp.asarray(self.spreads, dtype)[cell // len(self.betas)]
        keys = jax.random.split(jax.random.fold_in(key, index), len(SCALED_FIELDS))
        plant = {
            name: jnp.asarray(getattr(self.nominal, name), dtype)
            * (1.0 + spread * jax.random.uniform(keys[SCALED_FIELDS.index(name)], (), dtype, -1.0, 1.0))
            if name in SCALED_FIELDS
            else jnp.asarray(getattr(self.nominal, name), dtype)
            for name in PARAM_FIELDS
        }
        x0 = State(*(jnp.asarray(v, dtype) for v in self.x0))
        return Sample(plant=self.nominal.replace(**plant), beta=beta, x0=x0)


def grid_study(per_cell: int, seed: int) -> dict:
    dist = StratifiedBox(tuple(math.radians(b) for b in BETAS_DEG), SPREADS, per_cell)
    result = sweep(dist, n=dist.size, seed=seed)
    shape = (len(SPREADS), len(BETAS_DEG), per_cell)
    success = result.metrics["success"].reshape(shape)
    diverged = result.metrics["diverged"].reshape(shape)
    ise = result.metrics["ise"].reshape(shape)
    median_ise = np.full(shape[:2], np.nan)
    for i, j in np.ndindex(*shape[:2]):
        kept = ise[i, j][~diverged[i, j]]
        if kept.size:
            median_ise[i, j] = np.median(kept)
    in_band = np.abs(np.array(BETAS_DEG)) <= 20
    return {
        "betas_deg": list(BETAS_DEG),
        "spreads": list(SPREADS),
        "per_cell": per_cell,
        "success_rate": success.mean(axis=2).tolist(),
        "diverged_rate": diverged.mean(axis=2).tolist(),
        "median_ise": median_ise.tolist(),
        "success_vs_spread_beta_within_20deg": success[:, in_band].mean(axis=(1, 2)).tolist(),
        "summary": result.summary,
    }


def driver_study(n: int, seed: int) -> dict:
    result = sweep(n=n, seed=seed)
    nominal = pendulum()
    failed = ~result.metrics["success"]
    factors = {name: result.samples[name] / getattr(nominal, name) for name in SCALED_FIELDS}
    factors["beta_deg"] = np.degrees(result.samples["beta"])
    ranks = lambda x: np.argsort(np.argsort(x)).astype(float)  # noqa: E731
    correlation = {k: float(np.corrcoef(ranks(v), failed.astype(float))[0, 1]) for k, v in factors.items()}
    binned = {}
    for k, v in factors.items():
        edges = np.quantile(v, np.linspace(0, 1, 11))
        idx = np.clip(np.searchsorted(edges, v, side="right") - 1, 0, 9)
        binned[k] = {
            "centers": [float((edges[i] + edges[i + 1]) / 2) for i in range(10)],
            "failure_rate": [float(failed[idx == i].mean()) for i in range(10)],
        }
    return {
        "n": n,
        "failure_rate": float(failed.mean()),
        "rank_correlation_with_failure": correlation,
        "binned": binned,
        "summary": result.summary,
    }


def plot(grid: dict, drivers: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    FIGURES.mkdir(parents=True, exist_ok=True)
    for key, title, cmap, fmt in (
        ("success_rate", "success rate", "RdYlGn", "{:.2f}"),
        ("median_ise", "median ISE of non-diverged rollouts (m$^2$ s)", "viridis_r", "{:.1f}"),
    ):
        data = np.array(grid[key], dtype=float)
        fig, ax = plt.subplots(figsize=(9, 4.2))
        im = ax.imshow(data, origin="lower", aspect="auto", cmap=cmap)
        ax.set_xticks(range(len(grid["betas_deg"])), grid["betas_deg"])
        ax.set_yticks(range(len(grid["spreads"])), [f"±{int(100 * s)}%" for s in grid["spreads"]])
        ax.set_xlabel("incline beta (deg)")
        ax.set_ylabel("mass/inertia uncertainty")
        for i in range(data.shape[0]):
            for j in range(data.shape[1]):
                if np.isfinite(data[i, j]):
                    ax.text(j, i, fmt.format(data[i, j]), ha="center", va="center", fontsize=7)
        fig.colorbar(im, ax=ax, label=title)
        ax.set_title(
            f"Paper gains (16, 7, 4), fixed point, T = 40 s: {title}, {grid['per_cell']} rollouts/cell"
        )
        fig.tight_layout()
        fig.savefig(FIGURES / f"robustness_{key}_heatmap.png", dpi=120)
        plt.close(fig)

    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    ax.plot([100 * s for s in grid["spreads"]], grid["success_vs_spread_beta_within_20deg"], "o-")
    ax.set_xlabel("mass/inertia uncertainty ± (%)")
    ax.set_ylabel("success rate")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.set_title("Success vs uncertainty, beta ~ U[-20, 20] deg", fontsize=10)
    fig.tight_layout()
    fig.savefig(FIGURES / "robustness_success_vs_spread.png", dpi=120)
    plt.close(fig)

    names = list(drivers["binned"])
    fig, axes = plt.subplots(1, len(names), figsize=(3.0 * len(names), 3.2), sharey=True)
    for ax, name in zip(axes, names, strict=True):
        b = drivers["binned"][name]
        ax.plot(b["centers"], b["failure_rate"], "o-", color="tab:red")
        rho = drivers["rank_correlation_with_failure"][name]
        ax.set_title(f"{name} (rank corr {rho:+.2f})", fontsize=9)
        ax.set_xlabel("factor of nominal" if name != "beta_deg" else "beta (deg)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("failure rate")
    fig.suptitle(f"What drives failure: default box, {drivers['n']} rollouts", fontsize=10)
    fig.tight_layout()
    fig.savefig(FIGURES / "robustness_failure_drivers.png", dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-cell", type=int, default=512)
    ap.add_argument("--n-box", type=int, default=20_000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    grid = grid_study(args.per_cell, args.seed)
    drivers = driver_study(args.n_box, args.seed + 1)
    plot(grid, drivers)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "robustness.json").write_text(json.dumps({"grid": grid, "drivers": drivers}, indent=1) + "\n")
    brief = {
        "success_vs_spread": grid["success_vs_spread_beta_within_20deg"],
        "rank_correlation": drivers["rank_correlation_with_failure"],
    }
    print(json.dumps(brief, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
