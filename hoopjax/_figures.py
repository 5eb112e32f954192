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


def torque_limits(config: dict) -> list[tuple[float, str]]:
    """(torque, label) of every active limit on a motor's torque, from a run's configuration."""
    a = (config.get("hardware") or {}).get("actuator") or {}
    out = []
    if a.get("torque_limit") is not None:
        out.append((float(a["torque_limit"]), "torque limit (command)"))
    if a.get("type") == "dc_motor":  # N k_t I_max: less the gearbox's loss when driving, more when driven
        at_limit = a["gear_ratio"] * a["torque_constant"] * a["current_limit"]
        out.append((float(at_limit), f"motor current limit ({a['current_limit']:g} A) x N k_t"))
    return out


def run_caption(config: dict, scaled: str) -> tuple[str, str, str, bool]:
    """What a run's title says of it, from its recorded configuration: ``(scenario, law, scale,
    replay)``, the scale that of the true plant's ``scaled`` parameter over the nominal one's
    (``"1.5x nominal masses"``, or "" where the configuration has none)."""
    import pathlib

    plant, nominal = config.get("plant", {}), config.get("nominal", {})
    scale = f"{plant.get(scaled, 1.0) / nominal[scaled]:.3g}x nominal masses" if nominal.get(scaled) else ""
    gains = config.get("gains") or {}
    controller = config.get("controller", "pid")
    replay = controller == "replay"
    if controller == "pid" and gains:
        law = f"geometric PID (k_p, k_d, k_I) = ({gains['kp']:g}, {gains['kd']:g}, {gains['ki']:g})"
    elif replay:
        law = f"open-loop replay of {pathlib.Path(str(config.get('commands', 'a log'))).name}"
    else:
        law = str(controller).upper()
    scenario = "commands" if replay else str(config.get("scenario", "run")).replace("_", " ")
    return scenario, law, scale, replay


def play(fig, draw, frames: int, fps: int, speed: float, write) -> int:
    """Animate ``draw(frame)`` (blitted) over ``frames`` frames and hand it to ``write(animation,
    writer)`` with a GIF writer that records the speed-up; closes ``fig``; returns ``frames``."""
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    animation = FuncAnimation(fig, draw, frames=frames, blit=True)
    write(animation, PillowWriter(fps=fps, metadata={"comment": f"{speed:.2g}x real time"}))
    plt.close(fig)
    return frames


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
