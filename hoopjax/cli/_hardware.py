"""The hardware argument group (robot file, motor, limits, sampling, sensors, friction) and
its resolution into the loop's :class:`hoopjax.core.Hardware`."""

from __future__ import annotations

import argparse
import math
import pathlib

from hoopjax.cli._errors import UsageError
from hoopjax.cli._parse import parse_pairs

#: The flags of the controller's timing and estimator, which a command without a controller omits.
TIMING_FLAGS = ("--control-rate", "--delay", "--velocity", "--velocity-filter")


def add_hardware_options(p: argparse.ArgumentParser, defaults, timing: bool = True) -> None:
    """The robot's hardware (each off by default: the paper's ideal loop), its sensor channels those
    of the plant whose ``defaults`` are given; without ``timing``, the flags of
    :data:`TIMING_FLAGS` are left out (a command that runs no controller)."""
    channels = ",".join(f"{name}={unit.upper()}" for name, unit in defaults.CHANNEL_UNITS.items())
    g = p.add_argument_group("hardware (default: unlimited ideal actuator, exact state, continuous control)")
    if not timing:  # argparse has no way to drop an argument, so these go through a filter
        g = _Without(g, TIMING_FLAGS)
    g.add_argument(
        "--robot",
        metavar="FILE.toml",
        default=None,
        help="robot TOML file with any of the settings below; flags override it (default: none)",
    )
    g.add_argument(
        "--motor",
        metavar="FILE.toml",
        default=None,
        help="DC gear motor TOML file (default: an ideal torque source)",
    )
    g.add_argument(
        "--torque-limit",
        metavar="NM",
        type=float,
        default=None,
        help="|torque command| limit, N m (default none)",
    )
    g.add_argument(
        "--smooth-limit", action="store_true", default=None, help="tanh instead of a hard clip at the limits"
    )
    g.add_argument(
        "--control-rate",
        metavar="HZ",
        type=float,
        default=None,
        help="sampled controller rate, Hz (default continuous)",
    )
    g.add_argument(
        "--delay",
        metavar="PERIODS",
        type=int,
        default=None,
        help="latency in whole control periods (default 0)",
    )
    g.add_argument(
        "--noise",
        metavar="CH=STD,...",
        default=None,
        help=f"sensor noise std: {channels} (default none; needs --control-rate)",
    )
    g.add_argument(
        "--encoder-counts",
        metavar="N",
        type=float,
        default=None,
        help="encoder counts per revolution (default exact; needs --control-rate)",
    )
    g.add_argument(
        "--velocity",
        choices=("measured", "estimated"),
        default=None,
        help="velocities measured, or estimated from the encoder angles (default measured; "
        "estimated needs --control-rate)",
    )
    g.add_argument(
        "--velocity-filter",
        metavar="S",
        type=float,
        default=None,
        help="estimator filter time constant, s (default 0)",
    )
    g.add_argument(
        "--friction", metavar="NAME=VALUE,...", default=None,
        help="joint friction and rolling resistance: viscous=N*M*S/RAD,coulomb=N*M,rolling=C_RR "
        "(default none)",
    )  # fmt: skip


class _Without:
    """An argument group that ignores the flags it was told to leave out."""

    def __init__(self, group, flags):
        self._group, self._flags = group, flags

    def add_argument(self, flag, *args, **kwargs):
        if flag not in self._flags:
            self._group.add_argument(flag, *args, **kwargs)


def robot_file_settings(args):
    """The robot file's settings (none without ``--robot``), refused where its ``model``
    contradicts ``--model``."""
    from hoopjax import robot

    model = getattr(args, "model", None)
    settings = robot.load_robot(args.robot, model) if args.robot else robot.RobotSettings()
    if model is not None and settings.model not in (None, model):
        raise UsageError(f"--model {model} contradicts the robot file's model = {settings.model!r}")
    return settings


def hardware_settings(args):
    """The merged robot settings of the command line (robot file, then flags)."""
    from hoopjax import robot

    model = getattr(args, "model", None)
    settings = robot_file_settings(args)
    table = robot.tables(model or settings.model)
    flags = robot.RobotSettings(
        model=getattr(args, "model", None),
        actuator=getattr(args, "actuator", None),
        torque_limit=args.torque_limit,
        smooth_limit=args.smooth_limit,
        control_rate=getattr(args, "control_rate", None),
        delay=getattr(args, "delay", None) if isinstance(getattr(args, "delay", None), int) else None,
        encoder_counts=args.encoder_counts,
        velocity=getattr(args, "velocity", None),
        velocity_filter=getattr(args, "velocity_filter", None),
        noise=parse_pairs(args.noise, "--noise", table["noise"]) or None,
        friction=parse_pairs(args.friction, "--friction", table["friction"]) or None,
        motor=robot.load_motor(args.motor) if args.motor else None,
        motor_file=str(pathlib.Path(args.motor).resolve()) if args.motor else None,
    )
    for name in ("torque_limit", "control_rate", "delay", "encoder_counts", "velocity_filter"):
        value = getattr(args, name, None)
        if name != "delay" or isinstance(value, int):
            robot.check_setting(name, value, f"--{name.replace('_', '-')}")  # one line, exit 2
    return settings.merged(flags)


def resolve_hardware(args, dt_default: float, settings=None):
    """(settings, Hardware, dt) for the command line (``settings``: its merged settings, if read
    already); dt divides the control period when a rate is set."""
    from hoopjax import robot
    from hoopjax.simulation import step_for_rate

    settings = settings or hardware_settings(args)
    dt = args.dt
    if dt is None:
        dt = dt_default if settings.control_rate is None else step_for_rate(settings.control_rate, dt_default)
    if not (math.isfinite(dt) and dt > 0):
        raise UsageError(f"dt must be positive, got {dt:g}")
    return settings, robot.resolve(settings, dt), dt
