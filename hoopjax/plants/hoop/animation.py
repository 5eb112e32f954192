"""Animation of a recorded run: the incline, the hoop rolling, the pendulum or cart, the reference.

Positions in the incline frame (x up the slope, y along its normal) are those of
:mod:`hoopjax.model.lagrangian`: hoop centre ``(o, r)``, actuator mass
``(o + l sin theta_a, r - l cos theta_a)``; a spoke at the hoop angle
``theta = -o / r`` shows the rolling. The frame is rotated by the incline angle
beta for display. Written with matplotlib's Pillow writer (GIF).
"""

from __future__ import annotations

import math

import numpy as np

from hoopjax._figures import DPI as DPI
from hoopjax._figures import FPS as FPS
from hoopjax._figures import MAX_FRAMES as MAX_FRAMES
from hoopjax._figures import frame_count as frame_count
from hoopjax._figures import play, write_gif
from hoopjax._figures import saver as saver


def load_run(path) -> tuple[dict, dict]:
    """(arrays, config) of a ``hoopjax simulate`` file, with a one-line error for anything else."""
    import json

    from hoopjax._io import read_npz

    try:
        arrays = read_npz(path)
    except ValueError as err:
        raise ValueError(f"{path} is not a readable run file ({err})") from None
    missing = [name for name in ("t", "o", "theta_a", "o_ref", "config") if name not in arrays]
    if missing:
        raise ValueError(f"{path} is not a hoopjax simulate file: it lacks {', '.join(missing)}")
    lengths = {name: arrays[name].shape for name in ("t", "o", "theta_a", "o_ref")}
    if any(len(s) != 1 or s[0] < 2 for s in lengths.values()) or len(set(lengths.values())) != 1:
        raise ValueError(
            f"{path}: t, o, theta_a and o_ref must be 1-D of one length (2 or more), got {lengths}"
        )
    if not all(np.issubdtype(arrays[name].dtype, np.number) for name in lengths):
        raise ValueError(f"{path}: t, o, theta_a and o_ref must be numbers")
    try:
        config = json.loads(str(arrays.pop("config")))
        config["plant"]["r"], config["plant"]["l"], config["beta_deg"]
    except (ValueError, KeyError, TypeError):
        raise ValueError(f"{path}: its configuration is unreadable") from None
    return arrays, config


def render(arrays: dict, config: dict, write, *, title: str = "", fps: int = FPS) -> int:
    """Draw the run and hand the animation to ``write(animation, writer)``; returns the frame count.

    ``arrays``: ``t``, ``o``, ``theta_a``, ``o_ref`` (1-D, equal length); ``config``: the run's
    configuration (``plant.r``, ``plant.l``, ``beta_deg``, ``actuator_preset``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, o, theta_a, o_ref = (np.asarray(arrays[k], float) for k in ("t", "o", "theta_a", "o_ref"))
    r, l = float(config["plant"]["r"]), float(config["plant"]["l"])
    beta = math.radians(float(config["beta_deg"]))
    duration = float(t[-1] - t[0])
    frames, speed = frame_count(duration, fps)
    times = np.linspace(t[0], t[-1], frames)
    sample = lambda x: np.interp(times, t, x)  # noqa: E731
    o_f, th_f, ref_f = sample(o), sample(theta_a), sample(o_ref)
    rot = np.array([[math.cos(beta), -math.sin(beta)], [math.sin(beta), math.cos(beta)]])
    world = lambda x, y: rot @ np.array([x, y])  # noqa: E731

    finite = np.isfinite(o_f)
    shown = np.concatenate([o_f[finite], ref_f[np.isfinite(ref_f)]])
    if not finite.any() or not np.all(np.isfinite([r, l, beta])):
        raise ValueError("the run has no finite position to draw (it was not finite from its start)")
    lo = float(shown.min()) - 3 * r
    hi = float(shown.max()) + 3 * r
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    slope = np.array([world(lo, 0.0), world(hi, 0.0)])
    ax.plot(slope[:, 0], slope[:, 1], color="0.3", lw=2)
    corners = np.array([world(lo, 0.0), world(hi, 0.0), world(hi, -0.15), world(lo, -0.15)])
    ax.fill(corners[:, 0], corners[:, 1], color="0.85", zorder=0)
    circle = plt.Circle((0, 0), r, fill=False, lw=2, color="tab:blue")
    ax.add_patch(circle)
    (spoke,) = ax.plot([], [], color="tab:blue", lw=1)
    (arm,) = ax.plot([], [], color="0.2", lw=1.5)
    (bob,) = ax.plot([], [], "o", color="tab:red", ms=9)
    (marker,) = ax.plot([], [], "v", color="tab:green", ms=10, label="reference o_ref")
    # The readout sits at the bottom, clear of the scale bar (top left) and the legend (top right).
    stamp = ax.text(0.02, 0.02, "", transform=ax.transAxes, fontsize=9)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_aspect("equal")
    pad = 2 * r + l
    xs = np.array([world(lo, 0.0)[0], world(hi, 0.0)[0]])
    ys = np.array([world(lo, 0.0)[1], world(hi, 0.0)[1]])
    ax.set_xlim(xs.min() - pad, xs.max() + pad)
    ax.set_ylim(ys.min() - pad, ys.max() + 2 * pad)
    ax.set_axis_off()  # ticks cost most of each frame's drawing; a scale bar says the size
    x0, y0 = xs.min() - pad * 0.5, ys.max() + 1.5 * pad
    ax.plot([x0, x0 + 0.5], [y0, y0], color="0.2", lw=2)
    ax.text(x0 + 0.25, y0 + 0.03, "0.5 m", ha="center", va="bottom", fontsize=8)
    actuator = config.get("actuator_preset", "pendulum")
    ax.set_title(title or f"{actuator} hoop robot on a {math.degrees(beta):g} deg incline", fontsize=8)

    pace = f"   ({speed:.2g}x real time)" if speed > 1.05 else ""

    def draw(i):
        if not np.isfinite(o_f[i]):
            return circle, spoke, arm, bob, marker, stamp
        centre = world(o_f[i], r)
        theta = -o_f[i] / r
        rim = centre + rot @ np.array([-r * math.sin(theta), r * math.cos(theta)])
        mass = centre + rot @ np.array([l * math.sin(th_f[i]), -l * math.cos(th_f[i])])
        circle.center = tuple(centre)
        spoke.set_data([centre[0], rim[0]], [centre[1], rim[1]])
        arm.set_data([centre[0], mass[0]], [centre[1], mass[1]])
        bob.set_data([mass[0]], [mass[1]])
        tip = world(ref_f[i], 0.0) + rot @ np.array([0.0, 0.06])
        marker.set_data([tip[0]], [tip[1]])
        stamp.set_text(f"t = {times[i]:5.2f} s   o = {o_f[i]:+.3f} m   o_ref = {ref_f[i]:+.3f} m{pace}")
        return circle, spoke, arm, bob, marker, stamp

    return play(fig, draw, frames, fps, speed, write)


def save_gif(arrays: dict, config: dict, path, **kwargs) -> int:
    """Render the run to the GIF ``path`` (written to a temporary name, then renamed)."""
    return write_gif(render, arrays, config, path, **kwargs)
