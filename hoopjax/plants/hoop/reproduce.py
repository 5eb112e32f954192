"""Reproduce the paper's Section V simulations: figures, animations and a JSON summary.

Figures (each as PNG and PDF): hoop position against its reference, position
error with its settling band, settling time and ISE, hoop velocity against its
reference, angular-velocity error, actuator angle theta_a and speed omega_a, and
the actuator torque tau (with the torque limit, if any). Everything is committed
as one result (:class:`hoopjax._io.ResultFiles`).
"""

from __future__ import annotations

import json
import math
import pathlib

import numpy as np

from hoopjax._io import ResultFiles
from hoopjax.core import NONFINITE_START_MESSAGE, nonfinite_from_the_start
from hoopjax.plants.hoop.scenarios import (
    SCENARIOS,
    Scenario,
    omega_error,
    paper_scenario,
    summarize,
    to_npz_dict,
)

PANEL_TITLES = {
    "fixed_point": "(a) Fixed point",
    "linear_velocity": "(b) Linear velocity profile",
    "sinusoidal": "(c) Sinusoidal velocity profile",
}
FIGURE_FORMATS = ("png", "pdf")


def _velocity(scenario: Scenario, trajectory):
    """(o_dot, o_ref_dot): the hoop's velocity down the slope, o_dot = -r omega, and its reference."""
    import jax

    _, o_ref_dot, _ = jax.vmap(scenario.system.reference.derivatives)(trajectory.t)
    return -float(scenario.system.plant.params.r) * np.asarray(trajectory.states.omega), np.asarray(o_ref_dot)


#: name: (y label, extract(scenario, trajectory) -> (actual, reference or None), error plot?)
QUANTITIES = {
    "position": ("hoop position o (m)", lambda s, tr: (tr.states.o, tr.o_ref), False),
    "position_error": ("position error o_e (m)", lambda s, tr: (tr.states.o - tr.o_ref, None), True),
    "velocity": ("hoop velocity do/dt (m/s)", lambda s, tr: _velocity(s, tr), False),
    "omega_error": (
        "angular velocity error omega_e (rad/s)",
        lambda s, tr: (omega_error(s, tr), None),
        False,
    ),
    "theta_a": ("actuator angle theta_a (rad)", lambda s, tr: (tr.states.theta_a, None), False),
    "omega_a": ("actuator angular velocity omega_a (rad/s)", lambda s, tr: (tr.states.omega_a, None), False),
    "tau": ("actuator torque tau (N m)", lambda s, tr: (tr.tau, None), False),
}


def reproduce(
    out_dir,
    *,
    scenarios: dict[str, Scenario] | None = None,
    dtype=None,
    config: dict | None = None,
    animate: bool = True,
    progress: bool = False,
) -> dict:
    """Run the scenarios and commit figures, ``summary.json`` (and ``config.json`` and one GIF per
    scenario, if asked) into ``out_dir`` as one result. Returns the summary dict.

    ``scenarios`` defaults to the paper's three. ``progress``: a bar over the steps on stderr.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from tqdm.auto import tqdm

    from hoopjax._io import rounded
    from hoopjax.plants.hoop.animation import render, saver

    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scenarios = scenarios or {name: paper_scenario(name) for name in SCENARIOS}
    steps = len(scenarios) * (2 if animate else 1) + len(QUANTITIES)
    runs, summary = {}, {}
    bar = tqdm(total=steps, disable=not progress, desc="reproduce", leave=False)
    with ResultFiles(out, "reproduce") as files, bar:
        for name, scenario in scenarios.items():
            bar.set_postfix_str(f"simulating {name}")
            trajectory = scenario.run(dtype=dtype)
            m = trajectory.metrics
            if nonfinite_from_the_start(m.status, m.failure_time, scenario.dt):
                raise ValueError(f"{name}: {NONFINITE_START_MESSAGE}")
            runs[name] = (scenario, trajectory)
            summary[name] = summarize(trajectory, scenario.T, fixed_point=name == "fixed_point")
            bar.update(1)
        for key, (label, extract, is_error) in QUANTITIES.items():
            bar.set_postfix_str(f"plotting {key}")
            fig = _figure(plt, runs, summary, label, extract, is_error)
            for fmt in FIGURE_FORMATS:
                files.savefig(fig, f"{key}.{fmt}", dpi=120)
            plt.close(fig)
            bar.update(1)
        if animate:
            for name, (scenario, trajectory) in runs.items():
                bar.set_postfix_str(f"animating {name}")
                arrays = to_npz_dict(trajectory)
                title = f"{PANEL_TITLES.get(name, name)}\n{_caption(scenario)}"
                render(arrays, scenario.describe(), saver(files.path(f"{name}.gif")), title=title)
                bar.update(1)
        document = {**rounded(summary), "units": UNITS}
        if config is not None:
            document["config"] = config
            files.write_bytes("config.json", (json.dumps(config, indent=2) + "\n").encode())
        files.write_bytes("summary.json", (json.dumps(document, indent=2) + "\n").encode())
    return document


#: Units of the per-scenario fields of summary.json.
UNITS = {
    "ise": "m^2 s",
    "rms_error": "m",
    "settling_time_2pct": "s",
    "settling_band": "m",
    "peak_position": "m",
    "peak_time": "s",
    "final_abs_error": "m",
    "max_abs_omega_a": "rad/s",
    "max_abs_tau": "N m",
}


def _figure(plt, runs, summary, label, extract, is_error):
    fig, axes = plt.subplots(1, len(runs), figsize=(4.2 * len(runs), 3.4), squeeze=False)
    with_reference = False
    for ax, (name, (scenario, trajectory)) in zip(axes[0], runs.items(), strict=True):
        t = np.asarray(trajectory.t)
        actual, reference = extract(scenario, trajectory)
        if reference is not None:
            with_reference = True
            ax.plot(t, np.asarray(reference), color="tab:blue", label="reference")
        ax.plot(t, np.asarray(actual), color="tab:red", label="actual")
        ax.axhline(0.0, color="0.8", lw=0.8, zorder=0)
        limit = getattr(scenario.hardware.actuator, "tau_max", None)
        if label.startswith("actuator torque") and limit is not None:
            for sign in (-1, 1):
                ax.axhline(sign * float(limit), color="0.4", ls="--", lw=0.8)
        if is_error:
            row = summary[name]
            band = row["settling_band"]
            ax.axhspan(-band, band, color="tab:green", alpha=0.15, label=f"settling band ±{band:.3g} m")
            settle = row["settling_time_2pct"]
            if settle is not None:
                ax.axvline(settle, color="tab:green", ls="--", lw=0.8)
            text = f"ISE = {row['ise']:.3g} m² s\nsettling time = " + (
                f"{settle:.3g} s" if settle is not None else "never"
            )
            ax.text(0.97, 0.05, text, transform=ax.transAxes, ha="right", va="bottom", fontsize=8,
                    bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "0.8"})  # fmt: skip
            ax.legend(loc="upper right", fontsize=7)
        ax.set_title(PANEL_TITLES.get(name, name))
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel(label)
    if with_reference:
        axes[0][0].legend(loc="best")
    fig.suptitle(f"{label}: {_caption(next(iter(runs.values()))[0])}", fontsize=10)
    fig.tight_layout()
    return fig


def _caption(scenario: Scenario) -> str:
    s, d = scenario.system, scenario.describe()
    scale = float(s.plant.params.m_h) / float(scenario.model.m_h)
    k = d["gains"]
    law = f"gains (k_p, k_d, k_I) = ({k['kp']:g}, {k['kd']:g}, {k['ki']:g})" if k else "LQI controller"
    return (
        f"plant masses/inertias {scale:g}x nominal, beta = {math.degrees(float(s.plant.beta)):g} deg, {law}"
    )
