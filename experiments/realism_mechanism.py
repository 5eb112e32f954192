"""Why a sampled controller diverges less than the continuous one, measured.

The same 1024 box rollouts (seed 0) under the paper's gains with the continuous controller and
with the controller sampled at 100 Hz (zero-order hold, no delay): how outcomes move between
settled / oscillating (neither settled within 1 cm nor diverged) / diverged, and, for one plant
that diverges continuously but not when sampled, the actuator speed and torque of both loops.
Writes docs/results/realism_mechanism.json and docs/figures/realism_mechanism.png.
"""

from __future__ import annotations

import json
import os
import pathlib

os.environ.setdefault("XLA_FLAGS", f"--xla_force_host_platform_device_count={os.cpu_count() or 1}")

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import hoopjax as hj
from hoopjax.sweeps import box, sweep

ROOT = pathlib.Path(__file__).resolve().parent.parent
DT, N = 0.0025, 1024


def outcomes(result):
    m = result.metrics
    return np.where(m["diverged"], 2, np.where(m["success"], 0, 1))  # 0 settled, 1 oscillating, 2 diverged


def main() -> None:
    names = ("settled", "oscillating", "diverged")
    continuous = sweep(box(), n=N, seed=0, dt=DT, progress=False)
    sampled = sweep(
        box(), n=N, seed=0, dt=DT, progress=False, hardware=hj.Hardware(timing=hj.sampled(100.0, DT))
    )
    a, b = outcomes(continuous), outcomes(sampled)
    table = {names[i]: {names[j]: int(np.sum((a == i) & (b == j))) for j in range(3)} for i in range(3)}
    moved = (a == 2) & (b != 2)
    m = sampled.metrics
    oscillating = b == 1
    report = {
        "n": N,
        "continuous_to_sampled_100Hz": table,
        "rescued_from_divergence": int(moved.sum()),
        "rescued_median_max_abs_omega_a": float(np.median(m["max_abs_omega_a"][moved])),
        "rescued_median_tail_max_abs_error": float(np.median(m["tail_max_abs_error"][moved])),
        "oscillating_at_100Hz_median_tail_max_abs_error": float(
            np.median(m["tail_max_abs_error"][oscillating])
        ),
        "oscillating_at_100Hz_median_max_abs_omega_a": float(np.median(m["max_abs_omega_a"][oscillating])),
        "median_m_a_factor": {
            names[i]: float(np.median(continuous.samples["m_a"][a == i] / hj.pendulum().m_a))
            for i in range(3)
        },
    }
    # One rescued plant: the first one.
    i = int(np.flatnonzero(moved)[0])
    s = continuous.samples
    plant = hj.pendulum().replace(**{k: float(s[k][i]) for k in ("m_h", "I_h", "m_a", "I_a")})
    beta = float(s["beta"][i])
    args = (plant, hj.Controller(), hj.fixed_point(1.0), beta)
    runs = {
        "continuous": hj.simulate(*args, T=40.0, dt=DT, omega_a_limit=100.0),
        "sampled 100 Hz": hj.simulate(
            *args, T=40.0, dt=DT, omega_a_limit=100.0, hardware=hj.Hardware(timing=hj.sampled(100.0, DT))
        ),
    }
    report["example"] = {
        "index": i,
        "m_a_factor": float(s["m_a"][i] / hj.pendulum().m_a),
        "beta_deg": float(np.degrees(beta)),
        **{name: {"status": hj.Status(int(tr.metrics.status)).message,
                  "failure_time": float(tr.metrics.failure_time),
                  "max_abs_tau": float(tr.metrics.max_abs_tau)} for name, tr in runs.items()},
    }  # fmt: skip
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for (name, tr), color in zip(runs.items(), ("tab:red", "tab:blue"), strict=True):
        t = np.asarray(tr.t)
        alive = t <= min(float(tr.metrics.failure_time), 40.0)
        axes[0].plot(t[alive], np.asarray(tr.states.o - tr.o_ref)[alive], color=color, label=name)
        axes[1].plot(t[alive], np.asarray(tr.states.omega_a)[alive], color=color)
        axes[2].plot(t[alive], np.asarray(tr.tau)[alive], color=color, lw=0.7)
    axes[0].set_ylabel("o_e (m)")
    axes[1].set_ylabel("omega_a (rad/s)")
    axes[2].set_ylabel("motor torque (N m)")
    axes[2].set_xlabel("t (s)")
    axes[0].legend()
    for ax in axes:
        ax.grid(alpha=0.3)
    example = report["example"]
    title = f"One box plant (m_a x {example['m_a_factor']:.2f}, beta = {example['beta_deg']:.1f} deg)"
    fig.suptitle(f"{title}: continuous vs sampled PID", fontsize=10)
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / "figures" / "realism_mechanism.png", dpi=110)
    (ROOT / "docs" / "results" / "realism_mechanism.json").write_text(json.dumps(report, indent=1) + "\n")
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
