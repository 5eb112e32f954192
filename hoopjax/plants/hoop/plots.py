"""The figure of one hoop run: what ``hoopjax simulate`` draws beside its npz and ``hoopjax plot`` redraws.

Panels on one time axis: position against its reference; the position error with the
settling band, settling time and ISE; the velocity down the slope against the reference's;
the actuator angle; its speed with the rollout's speed bound; the torque applied and the
command, with every active limit labelled (the command's torque limit, and a DC motor's
current limit as the joint torque it allows); the motor current, where there is a motor.
The title names the plant, controller, gains and hardware.
"""

from __future__ import annotations

import math

import numpy as np

from hoopjax._figures import hardware_caption as hardware_caption
from hoopjax._figures import metrics_of as metrics_of
from hoopjax._figures import run_caption, save_figure, torque_limits
from hoopjax.plants.hoop.defaults import PAPER_BETA_DEG


def title(config: dict) -> str:
    """Plant, controller, gains and hardware of a run, on two lines."""
    scenario, law, scale, replay = run_caption(config, "m_h")
    plant_text = f"plant {scale}" if scale else "plant"
    return (
        f"{scenario}: {law}; {plant_text}, beta = {config.get('beta_deg', PAPER_BETA_DEG):g} deg\n"
        f"{hardware_caption(config.get('hardware'), replay)}"
    )


def draw(arrays: dict, config: dict, metrics: dict | None = None):
    """The run's figure (a matplotlib Figure); ``metrics``: the run's ``metric_*`` values."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    metrics = metrics or {}
    t = np.asarray(arrays["t"])
    o, o_ref = np.asarray(arrays["o"]), np.asarray(arrays["o_ref"])
    current = arrays.get("current")
    has_motor = ((config.get("hardware") or {}).get("actuator") or {}).get("type") == "dc_motor"
    rows = 4 if has_motor and current is not None else 3
    fig, axes = plt.subplots(rows, 2, figsize=(11, 2.6 * rows), sharex=True, squeeze=False)
    ax = axes.ravel()
    small = {"fontsize": 7, "framealpha": 0.85}

    ax[0].plot(t, o_ref, color="tab:blue", label="reference o_ref")
    ax[0].plot(t, o, color="tab:red", label="o")
    ax[0].set_ylabel("position o (m)")
    ax[0].legend(loc="best", **small)

    from hoopjax.core import SETTLE_FLOOR, SETTLE_FRACTION, STATUS_NAMES

    error = o - o_ref
    band = max(SETTLE_FRACTION * abs(float(error[0])), SETTLE_FLOOR)
    ax[1].axhspan(-band, band, color="tab:green", alpha=0.15, label=f"settling band ±{band:.3g} m")
    ax[1].plot(t, error, color="tab:red", label="o_e = o - o_ref")
    settle = metrics.get("settling_time")
    status = int(metrics.get("status", 0))
    failed_at = float(metrics["failure_time"]) if status and "failure_time" in metrics else None
    text = f"ISE {float(metrics['ise']):.3g} m² s" if "ise" in metrics else ""
    if failed_at is not None:
        text += f" up to the failure: {STATUS_NAMES.get(status, status)} at {failed_at:.3g} s"
    elif settle is not None and math.isfinite(float(settle)):
        ax[1].axvline(
            float(settle), color="tab:green", ls="--", lw=0.8, label=f"settled at {float(settle):.3g} s"
        )
        text += f", settled at {float(settle):.3g} s"
    elif "settling_time" in metrics:
        text += ", never settled"
    ax[1].set_title(text, fontsize=8)
    ax[1].set_ylabel("error o_e (m)")
    ax[1].legend(loc="upper right", **small)

    r = float(config.get("plant", {}).get("r", 0.18))
    ax[2].plot(t, np.gradient(o_ref, t), color="tab:blue", label="reference")
    ax[2].plot(t, -r * np.asarray(arrays["omega"]), color="tab:red", label="do/dt = -r omega")
    ax[2].set_ylabel("velocity (m/s)")
    ax[2].legend(loc="best", **small)

    ax[3].plot(t, np.asarray(arrays["theta_a"]), color="tab:purple")
    ax[3].set_ylabel("actuator angle theta_a (rad)")

    ax[4].plot(t, np.asarray(arrays["omega_a"]), color="tab:purple", label="omega_a")
    limit = config.get("omega_a_limit")
    if limit is not None and math.isfinite(limit):
        for sign in (-1, 1):
            ax[4].axhline(
                sign * limit, color="0.4", ls=":", lw=0.8, label="speed bound" if sign > 0 else None
            )
    ax[4].set_ylabel("actuator speed omega_a (rad/s)")
    ax[4].legend(loc="best", **small)

    ax[5].plot(t, np.asarray(arrays["tau"]), color="tab:orange", label="tau applied")
    if "command" in arrays:
        ax[5].plot(t, np.asarray(arrays["command"]), color="0.5", lw=0.8, alpha=0.8, label="command")
    for (value, label), style in zip(torque_limits(config), ("--", "-."), strict=False):
        for sign in (-1, 1):
            ax[5].axhline(
                sign * value,
                color="0.3",
                ls=style,
                lw=0.9,
                label=f"{label} ±{value:.3g} N m" if sign > 0 else None,
            )
    ax[5].set_ylabel("torque (N m)")
    ax[5].legend(loc="best", **small)

    if rows == 4:
        a = config["hardware"]["actuator"]
        ax[6].plot(t, np.asarray(current), color="tab:brown", label="current")
        for sign in (-1, 1):
            ax[6].axhline(sign * a["current_limit"], color="0.3", ls="--", lw=0.9,
                          label=f"current limit ±{a['current_limit']:g} A" if sign > 0 else None)  # fmt: skip
        ax[6].set_ylabel("motor current (A)")
        ax[6].legend(loc="best", **small)
        ax[7].axis("off")
    for i, a_ in enumerate(ax):
        a_.grid(alpha=0.3)
        if failed_at is not None and a_.axison:
            label = "frozen after the failure" if i == 0 else None
            a_.axvspan(failed_at, float(t[-1]), color="0.85", alpha=0.6, zorder=0, label=label)
    if failed_at is not None:
        ax[0].legend(loc="best", **small)
    for a_ in axes[-1]:
        a_.set_xlabel("t (s)")
    fig.suptitle(title(config), fontsize=9)
    fig.tight_layout()
    return fig


def draw_tracking(ax_position, ax_speed, arrays: dict, label: str) -> None:
    """Two panels of a run (``falsify``'s worst plant): its position against the reference, and
    the actuator's speed; ``arrays`` as :func:`~hoopjax.plants.hoop.scenarios.to_npz_dict` gives them."""
    t = np.asarray(arrays["t"])
    ax_position.plot(t, np.asarray(arrays["o_ref"]), label="reference")
    ax_position.plot(t, np.asarray(arrays["o"]), color="tab:red", label=label)
    ax_position.set_ylabel("hoop position o (m)")
    ax_position.legend(fontsize=8)
    ax_speed.plot(t, np.asarray(arrays["omega_a"]), color="tab:red")
    ax_speed.set_ylabel("actuator speed omega_a (rad/s)")


def save(arrays: dict, config: dict, metrics: dict | None, path) -> None:
    """Draw the run and write it to ``path`` (PNG or PDF by its suffix), atomically."""
    save_figure(draw, arrays, config, metrics, path)
