"""Animation of a recorded sphere run: a top view of the plane and a side view.

Top view (e1, e2): the shell's outline about its centre ``p``, its trail, the reference, the
pendulum's centre of mass ``p + (-l b3)`` projected on the plane, and the uphill direction.
Side view along e1 (e1, e3): the shell's outline about ``(x, r)``, the pendulum's arm to its
centre of mass ``(x, r) + (-l b3)``. ``b3`` is the pendulum's body axis 3 from ``q_a``. Written
with matplotlib's Pillow writer (GIF), at most :data:`MAX_FRAMES` frames.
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

_ARRAYS = ("t", "x", "y", "x_ref", "y_ref")


def load_run(path) -> tuple[dict, dict]:
    """(arrays, config) of a ``hoopjax simulate --model sphere`` file; one-line errors otherwise."""
    import json

    from hoopjax._io import read_npz

    try:
        arrays = read_npz(path)
    except ValueError as err:
        raise ValueError(f"{path} is not a readable run file ({err})") from None
    missing = [name for name in (*_ARRAYS, "q_a", "tau", "config") if name not in arrays]
    if missing:
        raise ValueError(f"{path} is not a hoopjax sphere simulate file: it lacks {', '.join(missing)}")
    n = arrays["t"].shape
    shapes = {name: arrays[name].shape for name in _ARRAYS}
    if len(n) != 1 or n[0] < 2 or any(s != n for s in shapes.values()):
        raise ValueError(f"{path}: {', '.join(_ARRAYS)} must be 1-D of one length (2 or more), got {shapes}")
    if arrays["q_a"].shape != (*n, 4) or arrays["tau"].shape != (*n, 3):
        raise ValueError(
            f"{path}: q_a must be n x 4 and tau n x 3, got {arrays['q_a'].shape}, {arrays['tau'].shape}"
        )
    if not all(np.issubdtype(arrays[name].dtype, np.number) for name in (*_ARRAYS, "q_a", "tau")):
        raise ValueError(f"{path}: its arrays must be numbers")
    try:
        config = json.loads(str(arrays.pop("config")))
        config["plant"]["r"], config["plant"]["l"], config["beta_deg"], config["psi_deg"]
    except (ValueError, KeyError, TypeError):
        raise ValueError(f"{path}: its configuration is unreadable") from None
    return arrays, config


def _body_axis_3(q) -> np.ndarray:
    """The third column of the rotation of unit quaternions ``q`` (scalar first)."""
    w, x, y, z = np.moveaxis(np.asarray(q, float), -1, 0)
    return np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], axis=-1)


def render(arrays: dict, config: dict, write, *, title: str = "", fps: int = FPS) -> int:
    """Draw the run and hand the animation to ``write(animation, writer)``; returns the frame count."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(arrays["t"], float)
    finite = np.isfinite(arrays["x"]) & np.isfinite(arrays["y"])
    if not finite.any():
        raise ValueError("the run has no finite position to animate")
    r, l = float(config["plant"]["r"]), float(config["plant"]["l"])
    p = np.stack([arrays["x"], arrays["y"]], axis=-1)
    ref = np.stack([arrays["x_ref"], arrays["y_ref"]], axis=-1)
    bob = -l * _body_axis_3(arrays["q_a"])
    frames, speed = frame_count(float(t[-1] - t[0]), fps)
    index = np.searchsorted(t, np.linspace(t[0], t[-1], frames))
    index = np.minimum(index, len(t) - 1)
    seen = np.concatenate([p[finite], ref[np.isfinite(ref).all(axis=-1)]])
    centre = 0.5 * (seen.min(axis=0) + seen.max(axis=0))
    half = (
        0.5 * float(np.max(seen.max(axis=0) - seen.min(axis=0))) + 2 * r
    )  # square: a flat path keeps its size
    lo, hi = centre - half, centre + half
    fig, (top, side) = plt.subplots(1, 2, figsize=(10, 4.6), gridspec_kw={"width_ratios": [1.4, 1]})
    top.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), xlabel="x (m)", ylabel="y (m)")
    top.set_aspect("equal", adjustable="box")
    top.plot(ref[:, 0], ref[:, 1], "b--", lw=0.8, label="reference")
    psi = math.radians(config["psi_deg"])
    if config["beta_deg"]:
        tail = np.asarray([0.1, 0.12])
        head = tail + 0.08 * np.asarray([math.cos(psi), math.sin(psi)])
        top.annotate("", xy=tuple(head), xytext=tuple(tail), xycoords="axes fraction",
                     arrowprops={"arrowstyle": "->", "color": "0.4"})  # fmt: skip
        top.text(*(head + 0.03 * (head - tail) / 0.08), "uphill", transform=top.transAxes, color="0.4",
                 ha="center", va="center", fontsize=8)  # fmt: skip
    (trail,) = top.plot([], [], "r", lw=1, label="shell centre")
    shell = plt.Circle((0, 0), r, fill=False, color="k")
    top.add_patch(shell)
    (bob_top,) = top.plot([], [], "o", color="C1", label="pendulum mass")
    (marker,) = top.plot([], [], "b*", ms=9)
    top.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=3, fontsize=7, title="top view",
               title_fontsize=9, frameon=False)  # fmt: skip
    side.set(xlim=(-2.2 * r, 2.2 * r), ylim=(-0.4 * r, 2.4 * r), xlabel="x - x(t) (m)",
             ylabel="height above the plane (m)", title="side view (x and height)")  # fmt: skip
    side.set_aspect("equal")
    side.axhline(0.0, color="0.3")
    side.add_patch(plt.Circle((0, r), r, fill=False, color="k"))
    (arm,) = side.plot([], [], "-", color="C1", lw=2)
    (bob_side,) = side.plot([], [], "o", color="C1", ms=8)
    stamp = side.text(0.02, 0.95, "", transform=side.transAxes, va="top", fontsize=9)
    from hoopjax.plants.sphere.plots import title as run_title

    fig.suptitle(title or run_title(config), fontsize=8)
    fig.tight_layout()

    def draw(frame):
        k = index[frame]
        trail.set_data(p[: k + 1, 0], p[: k + 1, 1])
        shell.center = tuple(p[k])
        bob_top.set_data([p[k, 0] + bob[k, 0]], [p[k, 1] + bob[k, 1]])
        marker.set_data([ref[k, 0]], [ref[k, 1]])
        arm.set_data([0.0, bob[k, 0]], [r, r + bob[k, 2]])
        bob_side.set_data([bob[k, 0]], [r + bob[k, 2]])
        error = float(np.hypot(*(p[k] - ref[k])))
        pace = f"  ({speed:.2g}x real time)" if speed > 1.05 else ""
        stamp.set_text(f"t = {t[k]:5.1f} s{pace}\n|p - p_ref| = {error:.3g} m")
        return trail, shell, bob_top, marker, arm, bob_side, stamp

    return play(fig, draw, frames, fps, speed, write)


def save_gif(arrays: dict, config: dict, path, **kwargs) -> int:
    """Render the run to the GIF ``path`` (written to a temporary name, then renamed)."""
    return write_gif(render, arrays, config, path, **kwargs)
