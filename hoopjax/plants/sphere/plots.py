"""The sphere's run as a figure: its path in the plane against the reference, the position error
with its settling band, the three torques, and the pendulum's tilt from the vertical."""

from __future__ import annotations

import types

import numpy as np

from hoopjax.core import SETTLE_FLOOR, SETTLE_FRACTION, Trajectory
from hoopjax.plants.sphere._plant import Sphere


def tilt_deg(q_a, beta: float, psi: float) -> np.ndarray:
    """The pendulum's angle from hanging straight down (deg), at every sample: from the plant's
    :meth:`~hoopjax.plants.sphere.Sphere.excursion`, ``(1 - cos tilt) / 2``."""
    q_a = np.asarray(q_a)
    excursion = np.asarray(Sphere(beta=beta, psi=psi).excursion(types.SimpleNamespace(q_a=q_a)))
    return np.degrees(np.arccos(np.clip(1.0 - 2.0 * excursion, -1.0, 1.0)))


def draw(trajectory: Trajectory, beta: float, psi: float, title: str = "", torque_limit: float | None = None):
    """A matplotlib figure of the run (``beta``, ``psi``: the incline, rad; ``torque_limit``: N m,
    drawn on the torque panel when given)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(trajectory.t)
    p = np.asarray(trajectory.states.p)
    ref = np.broadcast_to(np.asarray(trajectory.o_ref), p.shape)
    error = np.linalg.norm(p - ref, axis=-1)
    band = max(SETTLE_FRACTION * error[0], SETTLE_FLOOR)
    tau = np.asarray(trajectory.tau)
    fig, axes = plt.subplots(2, 2, figsize=(11, 8), layout="constrained")
    ax = axes[0, 0]
    ax.plot(ref[:, 0], ref[:, 1], "b--", label="reference")
    ax.plot(ref[-1, 0], ref[-1, 1], "b*", ms=10, label="reference at the end")
    ax.plot(p[:, 0], p[:, 1], "r", label="shell centre")
    ax.plot(p[0, 0], p[0, 1], "ko", label="start")
    uphill = np.asarray([np.cos(psi), np.sin(psi)])
    ax.annotate("", xy=p[0] + 0.5 * uphill, xytext=p[0], arrowprops={"arrowstyle": "->", "color": "0.4"})
    ax.text(*(p[0] + 0.55 * uphill), "uphill", color="0.4")
    ax.set(xlabel="x (m)", ylabel="y (m)", title="path in the plane")
    ax.set_aspect("equal", adjustable="datalim")  # a flat path widens the limits, not the panel
    ax.legend(loc="best")
    ax = axes[0, 1]
    ax.semilogy(t, np.maximum(error, 1e-9), "r", label="|p - p_ref|")
    ax.axhline(band, color="0.5", ls=":", label=f"settling band {band:.3g} m")
    ax.set(xlabel="t (s)", ylabel="position error (m)", title="position error")
    ax.legend(loc="upper right")
    ax = axes[1, 0]
    for i, color in enumerate(("C0", "C1", "C2")):
        ax.plot(t, tau[:, i], color, label=f"tau_{i + 1}")
    if torque_limit is not None:
        ax.axhline(torque_limit, color="k", ls="--", lw=0.8, label=f"limit +-{torque_limit:g} N m")
        ax.axhline(-torque_limit, color="k", ls="--", lw=0.8)
    ax.set(xlabel="t (s)", ylabel="motor torque (N m)", title="torques (plane frame, on the pendulum)")
    ax.legend(loc="best")
    ax = axes[1, 1]
    ax.plot(t, tilt_deg(trajectory.states.q_a, beta, psi), "C3")
    ax.axhline(90.0, color="0.5", ls=":", label="horizontal")
    ax.set(xlabel="t (s)", ylabel="tilt from hanging (deg)", title="pendulum")
    ax.legend(loc="upper right")
    if title:
        fig.suptitle(title)
    return fig
