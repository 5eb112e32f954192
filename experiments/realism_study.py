"""Where the paper's continuous-time, unbounded-input analysis stops describing the robot.

Over the default box (m_h, I_h, m_a, I_a x U[0.5, 1.5], beta ~ U[-20, 20] deg, the paper's
initial state, fixed point 1 m, 40 s) with the paper's gains, and with the LQI controller:
success and divergence against the torque limit, the control rate, the delay and the sensor
noise, one at a time, and a heat map of success over torque limit x control rate. Every
configuration runs the same rollouts (seed 0: common random numbers), so differences between
configurations are paired. Writes docs/results/realism.json and docs/figures/realism_*.png.

    python experiments/realism_study.py [--n 1024]
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import time

os.environ.setdefault("XLA_FLAGS", f"--xla_force_host_platform_device_count={os.cpu_count() or 1}")

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import hoopjax as hj
from hoopjax.robot import RobotSettings, resolve
from hoopjax.simulation import step_for_rate
from hoopjax.sweeps import box, sweep

ROOT = pathlib.Path(__file__).resolve().parent.parent
TORQUES = [1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0]
RATES = [10.0, 20.0, 50.0, 100.0, 200.0, 400.0, 1000.0]
DELAYS = [0, 1, 2, 3, 4, 5]
NOISE = [0.0, 0.5, 1.0, 2.0, 5.0, 10.0]  # x (0.5 mm, 0.01 rad/s, 1 mrad, 0.02 rad/s)
BASE_NOISE = {"o": 5e-4, "omega": 0.01, "theta_a": 1e-3, "omega_a": 0.02}


def run(settings: RobotSettings, controller_name: str, n: int) -> dict:
    dt = 0.0025 if settings.control_rate is None else step_for_rate(settings.control_rate, 0.0025)
    controller = hj.lqi() if controller_name == "lqi" else None
    s = sweep(
        box(), n=n, seed=0, dt=dt, controller=controller, hardware=resolve(settings, dt), progress=False
    )
    m = s.summary
    return {"success": m["success_rate"], "diverged": m["diverged_rate"], "capped_ise": m["mean_capped_ise"],
            "tau_p95": m["max_abs_tau_p95"], "dt": dt}  # fmt: skip


def smallest_within(rows, xs, ideal, points=0.02):
    """The smallest setting from which on success stays within ``points`` of the ideal loop's."""
    ok = [row["success"] >= ideal - points for row in rows]
    return next((xs[i] for i in range(len(xs)) if all(ok[i:])), None)


def study(n: int) -> dict:
    results = {"n": n, "controllers": {}}
    for name in ("pid", "lqi"):
        t0 = time.perf_counter()
        r = {"ideal": run(RobotSettings(), name, n)}
        r["torque"] = [run(RobotSettings(torque_limit=t), name, n) for t in TORQUES]
        r["rate"] = [run(RobotSettings(control_rate=f), name, n) for f in RATES]
        r["delay"] = [run(RobotSettings(control_rate=100.0, delay=d), name, n) for d in DELAYS]
        scaled = [{k: v * x for k, v in BASE_NOISE.items()} if x else None for x in NOISE]
        r["noise"] = [run(RobotSettings(control_rate=100.0, noise=noise), name, n) for noise in scaled]
        r["heat"] = [
            [run(RobotSettings(torque_limit=t, control_rate=f), name, n) for t in TORQUES] for f in RATES
        ]
        ideal = r["ideal"]["success"]
        r["smallest_torque_within_2_points"] = smallest_within(r["torque"], TORQUES, ideal)
        r["smallest_rate_within_2_points"] = smallest_within(r["rate"], RATES, ideal)
        r["wall_s"] = time.perf_counter() - t0
        results["controllers"][name] = r
        keys = ("ideal", "smallest_torque_within_2_points", "smallest_rate_within_2_points", "wall_s")
        print(name, json.dumps({k: r[k] for k in keys}), flush=True)
    return results


def plot(results: dict, out: pathlib.Path) -> None:
    labels = {"pid": "geometric PID (16, 7, 4)", "lqi": "LQI (default weights)"}
    panels = [
        ("torque", TORQUES, "torque limit (N m)", True),
        ("rate", RATES, "control rate (Hz)", True),
        ("delay", DELAYS, "delay (periods at 100 Hz)", False),
        ("noise", NOISE, "noise (x base level)", False),
    ]
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.8))
    for ax, (key, xs, label, log) in zip(axes, panels, strict=True):
        for name, r in results["controllers"].items():
            color = "tab:red" if name == "pid" else "tab:blue"
            ax.plot(
                xs, [row["success"] for row in r[key]], "o-", color=color, label=f"{labels[name]}: success"
            )
            ax.plot(
                xs,
                [row["diverged"] for row in r[key]],
                "s--",
                color=color,
                alpha=0.6,
                label=f"{labels[name]}: diverged",
            )
            ax.axhline(r["ideal"]["success"], color=color, lw=0.8, ls=":")
        ax.set_xlabel(label)
        if log:
            ax.set_xscale("log")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("fraction of rollouts")
    axes[0].legend(fontsize=7, loc="upper left")
    fig.suptitle(f"Hardware limits over the +-50 % box, beta ~ U[-20, 20] deg ({results['n']} rollouts each; "
                 "dotted: ideal loop's success)", fontsize=10)  # fmt: skip
    fig.tight_layout()
    fig.savefig(out / "realism_one_at_a_time.png", dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.4))
    for ax, (name, r) in zip(axes, results["controllers"].items(), strict=True):
        grid = np.array([[cell["success"] for cell in row] for row in r["heat"]])
        im = ax.imshow(
            grid, origin="lower", cmap="viridis", vmin=0, vmax=max(0.01, grid.max()), aspect="auto"
        )
        ax.set_xticks(range(len(TORQUES)), [f"{t:g}" for t in TORQUES])
        ax.set_yticks(range(len(RATES)), [f"{f:g}" for f in RATES])
        for i in range(len(RATES)):
            for j in range(len(TORQUES)):
                ax.text(j, i, f"{grid[i, j]:.2f}", ha="center", va="center", fontsize=7,
                        color="white" if grid[i, j] < 0.6 * grid.max() else "black")  # fmt: skip
        ax.set_xlabel("torque limit (N m)")
        ax.set_ylabel("control rate (Hz)")
        ax.set_title(f"{labels[name]}: success (ideal loop {r['ideal']['success']:.2f})", fontsize=10)
        fig.colorbar(im, ax=ax)
    fig.tight_layout()
    fig.savefig(out / "realism_heatmap.png", dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1024)
    args = parser.parse_args()
    results = study(args.n)
    (ROOT / "docs" / "results").mkdir(parents=True, exist_ok=True)
    (ROOT / "docs" / "results" / "realism.json").write_text(json.dumps(results, indent=1) + "\n")
    plot(results, ROOT / "docs" / "figures")
    print("wrote docs/results/realism.json and docs/figures/realism_*.png")


if __name__ == "__main__":
    main()
