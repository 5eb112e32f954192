"""Reproduce the paper's Section V simulations: figures and a JSON summary."""

from __future__ import annotations

import json
import pathlib

import numpy as np

from hoopjax._io import atomic_savefig, atomic_write_bytes
from hoopjax.scenarios import SCENARIOS, Scenario, omega_error, paper_scenario, summarize

PANEL_TITLES = {
    "fixed_point": "(a) Fixed point",
    "linear_velocity": "(b) Linear velocity profile",
    "sinusoidal": "(c) Sinusoidal velocity profile",
}


def reproduce(out_dir, *, scenarios: dict[str, Scenario] | None = None, dtype=None) -> dict:
    """Run the three scenarios, write four PNG figures and summary.json into ``out_dir``.

    Returns the summary dict. ``scenarios`` defaults to the paper's settings.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scenarios = scenarios or {name: paper_scenario(name) for name in SCENARIOS}
    runs = {}
    summary = {}
    for name, scenario in scenarios.items():
        trajectory = scenario.run(dtype=dtype)
        runs[name] = (scenario, trajectory)
        summary[name] = summarize(trajectory, scenario.T)

    quantities = {
        "position": ("hoop position o (m)", lambda s, tr: tr.states.o, True),
        "position_error": ("position error o_e (m)", lambda s, tr: tr.states.o - tr.o_ref, False),
        "omega_error": (
            "angular velocity error omega_e (rad/s)",
            lambda s, tr: omega_error(s.system, tr),
            False,
        ),
        "omega_a": ("actuator angular velocity omega_a (rad/s)", lambda s, tr: tr.states.omega_a, False),
    }
    for key, (label, extract, with_reference) in quantities.items():
        fig, axes = plt.subplots(1, len(runs), figsize=(4.2 * len(runs), 3.4), squeeze=False)
        for ax, (name, (scenario, trajectory)) in zip(axes[0], runs.items(), strict=False):
            t = np.asarray(trajectory.t)
            if with_reference:
                ax.plot(t, np.asarray(trajectory.o_ref), color="tab:blue", label="reference")
            ax.plot(t, np.asarray(extract(scenario, trajectory)), color="tab:red", label="actual")
            ax.axhline(0.0, color="0.8", lw=0.8, zorder=0)
            ax.set_title(PANEL_TITLES.get(name, name))
            ax.set_xlabel("t (s)")
            ax.grid(alpha=0.3)
        axes[0][0].set_ylabel(label)
        if with_reference:
            axes[0][0].legend(loc="best")
        fig.suptitle(f"{label}: {_caption(next(iter(runs.values()))[0])}", fontsize=10)
        fig.tight_layout()
        atomic_savefig(fig, out / f"{key}.png", dpi=120)
        plt.close(fig)

    atomic_write_bytes(out / "summary.json", (json.dumps(summary, indent=2) + "\n").encode())
    return summary


def _caption(scenario: Scenario) -> str:
    s = scenario.system
    k = s.controller.gains
    scale = float(s.plant.m_h) / float(s.controller.nominal.m_h)
    return (
        f"plant masses/inertias {scale:g}x nominal, beta = {np.degrees(float(s.beta)):g} deg, "
        f"gains (k_p, k_d, k_I) = ({float(k.kp):g}, {float(k.kd):g}, {float(k.ki):g})"
    )
