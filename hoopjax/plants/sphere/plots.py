"""The figure of one sphere run: what ``hoopjax simulate --model sphere`` draws beside its npz,
``hoopjax plot`` redraws and ``hoopjax reproduce --model sphere`` writes for each scenario.

Four panels: the shell centre's path in the plane against the reference (with the uphill
direction); the position error with the settling band; the three torques with every active limit;
the pendulum's tilt from hanging straight down. The title names the scenario, controller, gains,
plant, incline and hardware.
"""

from __future__ import annotations

import math
import types

import numpy as np

from hoopjax._figures import hardware_caption, run_caption, save_figure, torque_limits
from hoopjax._figures import metrics_of as metrics_of
from hoopjax.core import SETTLE_FLOOR, SETTLE_FRACTION, Trajectory
from hoopjax.plants.sphere._plant import Sphere
from hoopjax.plants.sphere.defaults import INCLINE_DEG


def tilt_deg(q_a, beta: float, psi: float) -> np.ndarray:
    """The pendulum's angle from hanging straight down (deg), at every sample: from the plant's
    :meth:`~hoopjax.plants.sphere.Sphere.excursion`, ``(1 - cos tilt) / 2``."""
    q_a = np.asarray(q_a)
    excursion = np.asarray(Sphere(beta=beta, psi=psi).excursion(types.SimpleNamespace(q_a=q_a)))
    return np.degrees(np.arccos(np.clip(1.0 - 2.0 * excursion, -1.0, 1.0)))


def title(config: dict) -> str:
    """Scenario, controller, gains, plant and incline of a run, and its hardware, on two lines."""
    scenario, law, scale, replay = run_caption(config, "m_s")
    plant_text = f"sphere {scale}" if scale else "sphere"
    incline = (f"beta = {config.get('beta_deg', INCLINE_DEG['beta']):g} deg rising along "
               f"psi = {config.get('psi_deg', INCLINE_DEG['psi']):g} deg")  # fmt: skip
    return f"{scenario}: {law}; {plant_text}, {incline}\n{hardware_caption(config.get('hardware'), replay)}"


def draw(arrays: dict, config: dict, metrics: dict | None = None):
    """A matplotlib figure of the run from the arrays ``simulate`` writes
    (:func:`hoopjax.plants.sphere.scenarios.to_npz_dict`) and its configuration."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    del metrics
    beta = math.radians(config.get("beta_deg", INCLINE_DEG["beta"]))
    psi = math.radians(config.get("psi_deg", INCLINE_DEG["psi"]))
    t = np.asarray(arrays["t"])
    p = np.stack([arrays["x"], arrays["y"]], axis=-1)
    ref = np.stack([arrays["x_ref"], arrays["y_ref"]], axis=-1)
    error = np.linalg.norm(p - ref, axis=-1)
    band = max(SETTLE_FRACTION * error[0], SETTLE_FLOOR)
    tau = np.asarray(arrays["tau"])
    fig, axes = plt.subplots(2, 2, figsize=(11, 8), layout="constrained")
    ax = axes[0, 0]
    ax.plot(ref[:, 0], ref[:, 1], "b--", label="reference")
    ax.plot(ref[-1, 0], ref[-1, 1], "b*", ms=10, label="reference at the end")
    ax.plot(p[:, 0], p[:, 1], "r", label="shell centre")
    ax.plot(p[0, 0], p[0, 1], "ko", label="start")
    if beta:
        uphill = np.asarray([np.cos(psi), np.sin(psi)])
        ax.annotate("", xy=p[0] + 0.5 * uphill, xytext=p[0], arrowprops={"arrowstyle": "->", "color": "0.4"})
        ax.text(*(p[0] + 0.55 * uphill), "uphill", color="0.4")
    ax.set(xlabel="x (m)", ylabel="y (m)")
    ax.set_aspect("equal", adjustable="datalim")  # a flat path widens the limits, not the panel
    # Above the panel: inside it, a closed path (a circle) leaves no free corner.
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=4, fontsize=8, frameon=False,
              title="path in the plane")  # fmt: skip
    ax = axes[0, 1]
    ax.semilogy(t, np.maximum(error, 1e-9), "r", label="|p - p_ref|")
    ax.axhline(band, color="0.5", ls=":", label=f"settling band {band:.3g} m")
    ax.set(xlabel="t (s)", ylabel="position error (m)", title="position error")
    ax.legend(loc="upper right")
    ax = axes[1, 0]
    for i, color in enumerate(("C0", "C1", "C2")):
        ax.plot(t, tau[:, i], color, label=f"tau_{i + 1}")
    for (limit, label), style in zip(torque_limits(config), ("--", "-."), strict=False):
        ax.axhline(limit, color="k", ls=style, lw=0.8, label=f"{label}: +-{limit:.3g} N m, each motor")
        ax.axhline(-limit, color="k", ls=style, lw=0.8)
    ax.set(xlabel="t (s)", ylabel="motor torque (N m)", title="torques (plane frame, on the pendulum)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3, fontsize=8)  # below: clear of the data
    ax = axes[1, 1]
    ax.plot(t, tilt_deg(arrays["q_a"], beta, psi), "C3")
    ax.axhline(90.0, color="0.5", ls=":", label="horizontal")
    ax.set(xlabel="t (s)", ylabel="tilt from hanging (deg)", title="pendulum")
    ax.legend(loc="upper right")
    fig.suptitle(title(config))
    return fig


def draw_tracking(ax_position, ax_speed, arrays: dict, label: str) -> None:
    """Two panels of a run (``falsify``'s worst plant): the shell centre's distance from the
    reference, and the pendulum's angular speed; ``arrays`` as
    :func:`~hoopjax.plants.sphere.scenarios.to_npz_dict` gives them."""
    t = np.asarray(arrays["t"])
    error = np.hypot(np.asarray(arrays["x"]) - arrays["x_ref"], np.asarray(arrays["y"]) - arrays["y_ref"])
    ax_position.plot(t, error, color="tab:red", label=label)
    ax_position.set_ylabel("distance to the reference (m)")
    ax_position.legend(fontsize=8)
    ax_speed.plot(t, np.linalg.norm(np.asarray(arrays["omega_a"]), axis=-1), color="tab:red")
    ax_speed.set_ylabel("pendulum speed |omega_a| (rad/s)")


def draw_trajectory(trajectory: Trajectory, name: str = "run", **config):
    """The figure of a :class:`~hoopjax.core.Trajectory` of the sphere; ``config``: what the title
    and panels read (a scenario's ``describe()``: ``beta_deg``, ``psi_deg``, ``controller``,
    ``gains``, ``plant``, ``nominal``; ``hardware``)."""
    from hoopjax.plants.sphere.scenarios import to_npz_dict

    return draw(to_npz_dict(trajectory), {"scenario": name, **config})


def save(arrays: dict, config: dict, metrics: dict | None, path) -> None:
    """Draw the run and write it to ``path`` (PNG or PDF by its suffix), atomically."""
    save_figure(draw, arrays, config, metrics, path)
