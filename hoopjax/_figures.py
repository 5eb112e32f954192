"""What every plant's figures and animations share: the hardware caption of a run's recorded
configuration, and the GIF's frame budget (JAX-free)."""

from __future__ import annotations

#: Frames per second of the GIF; runs longer than ``MAX_FRAMES / fps`` seconds are sped up
#: (the GIF's time readout and the command's report say by how much).
FPS = 10
MAX_FRAMES = 200
DPI = 72


def hardware_caption(hardware: dict | None, replay: bool = False) -> str:
    """One line on the hardware a run was made with (from its recorded configuration); a
    ``replay`` holds logged commands, so it has no control rate of its own."""
    if not hardware:
        return "ideal loop"
    a = hardware.get("actuator") or {}
    parts = ["DC gear motor" if a.get("type") == "dc_motor" else "ideal torque source"]
    if a.get("torque_limit") is not None:
        parts.append(f"{'smooth ' if a.get('smooth_limit') else ''}limit {a['torque_limit']:g} N m")
    rate = hardware.get("control_rate_hz")
    if replay:
        parts.append("each logged command held to the next row")
    else:
        parts.append("continuous control" if rate is None else f"{rate:g} Hz control")
    if hardware.get("delay_periods"):
        parts.append(f"delay {hardware['delay_periods']} period(s)")
    sensors = hardware.get("sensors")
    if sensors:
        if sensors.get("encoder_counts"):
            parts.append(f"{sensors['encoder_counts']:g}-count encoders")
        if sensors.get("noise"):
            parts.append("sensor noise")
        parts.append(f"{sensors.get('velocity', 'measured')} velocities")
    if hardware.get("friction"):
        parts.append("friction")
    return ", ".join(parts)


def frame_count(duration: float, fps: int = FPS) -> tuple[int, float]:
    """(frames, speed-up over real time) of a run of ``duration`` s: ``fps`` frames a second of
    the run, at most :data:`MAX_FRAMES` (then the GIF plays faster than real time)."""
    frames = max(2, min(MAX_FRAMES, int(duration * fps) + 1))
    return frames, duration / max(frames / fps, 1e-9)


def saver(path):
    """``write`` for :func:`render`: save the animation to ``path`` with the given writer."""
    return lambda animation, writer: animation.save(str(path), writer=writer, dpi=DPI)


def metrics_of(arrays: dict) -> dict:
    """The ``metric_*`` values a simulate file stores, by name."""
    import numpy as np

    return {k[len("metric_") :]: float(np.asarray(v)) for k, v in arrays.items() if k.startswith("metric_")}


def save_figure(draw, arrays: dict, config: dict, metrics: dict | None, path) -> None:
    """A plant's ``draw(arrays, config, metrics)`` written to ``path`` (PNG or PDF by its suffix),
    atomically."""
    import matplotlib.pyplot as plt

    from hoopjax._io import atomic_savefig

    fig = draw(arrays, config, metrics)
    try:
        atomic_savefig(fig, path, dpi=110)
    finally:
        plt.close(fig)


def write_gif(render, arrays: dict, config: dict, path, **kwargs) -> int:
    """A plant's ``render(arrays, config, write, **kwargs)`` to the GIF ``path`` (written to a
    temporary name, then renamed); returns the frame count."""
    from hoopjax._io import atomic_path

    with atomic_path(path) as tmp:
        return render(arrays, config, saver(tmp), **kwargs)
