"""The problem argument group of every command that runs the loop: the model, the true
plant, the controller and its gains, the horizon and step, the precision; and their
resolution (one place for each default, read from the plant's JAX-free defaults)."""

from __future__ import annotations

import argparse
import math

from hoopjax.cli._errors import UsageError
from hoopjax.cli._hardware import add_hardware_options, resolve_hardware
from hoopjax.cli._parse import GAINS_TEXT, parse_gains, parse_plant, seed_value
from hoopjax.plants import DEFAULT_PLANT, names
from hoopjax.plants.hoop.defaults import (
    ACTUATORS,
    BOX_STANDARD_ERRORS,
    CONTROLLERS,
    PAPER_BETA_DEG,
    PAPER_DT,
    PAPER_PLANT_SCALE,
    PAPER_T,
)


def add_model_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--model", choices=names(), default=None,
        help=f"the robot, by its registered name (default {DEFAULT_PLANT}, or the robot file's model)",
    )  # fmt: skip


def add_controller_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--controller", choices=CONTROLLERS, default=CONTROLLERS[0],
        help="geometric PID (with --gains) or LQI designed for the same model (default pid)",
    )  # fmt: skip


def add_gains_option(p: argparse.ArgumentParser, required: bool = False) -> None:
    p.add_argument(
        "--gains", default=None, required=required, metavar="KP,KD,KI",
        help="kp,kd,ki of the PID" + ("" if required else f" (default {GAINS_TEXT})"),
    )  # fmt: skip


def add_actuator_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--actuator", choices=ACTUATORS, default=None, help=f"(default {ACTUATORS[0]})")


def add_seed_option(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--seed", type=seed_value, default=0, help=f"{what} (default 0)")


def add_x64_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--x64", action="store_true", help="compute in float64")


def add_progress_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_step_option(p: argparse.ArgumentParser, default: float) -> None:
    p.add_argument(
        "--dt", type=float, default=None,
        help=f"RK4 step in seconds (default {default:g}, or the largest below it that divides the control "
        "period)",
    )  # fmt: skip


def add_scenario_options(p: argparse.ArgumentParser, precision: bool = True) -> None:
    """Model, incline, true plant, actuator, controller, horizon, step, precision (``--x64``,
    unless the command has its own) and hardware."""
    add_model_option(p)
    p.add_argument("--beta-deg", type=float, default=PAPER_BETA_DEG,
                   help=f"incline angle in degrees (default {PAPER_BETA_DEG:g})")  # fmt: skip
    p.add_argument(
        "--plant", default=None, metavar="NAME=VALUE,...",
        help="true-plant parameters in SI units: m_h=KG,I_h=KG*M^2,r=M,m_a=KG,I_a=KG*M^2,l=M,g=M/S^2 "
        "(default: the nominal model, masses and inertias x --plant-scale)",
    )  # fmt: skip
    p.add_argument(
        "--plant-scale", type=float, default=None,
        help=f"multiply the m_h, I_h, m_a, I_a not given with --plant (default {PAPER_PLANT_SCALE:g}, the "
        "paper's model error; 1 with --robot: a robot file is that robot)",
    )  # fmt: skip
    add_actuator_option(p)
    add_gains_option(p)
    add_controller_option(p)
    p.add_argument(
        "--T", type=float, default=PAPER_T, help=f"horizon in seconds (default {PAPER_T:g}, the paper's)"
    )
    add_step_option(p, PAPER_DT)
    if precision:
        add_x64_option(p)
    add_hardware_options(p)


def add_box_from_options(p: argparse.ArgumentParser) -> None:
    """``--box-from``: the box of an identification instead of +-spread of nominal."""
    p.add_argument(
        "--box-from", default=None, metavar="DIR/identify.json",
        help="the box of what an identification left uncertain: each identified plant parameter "
        "within --box-k standard errors, the others at the robot's values (default: +-spread)",
    )  # fmt: skip
    p.add_argument(
        "--box-k", type=float, default=BOX_STANDARD_ERRORS, metavar="K",
        help=f"standard errors on either side of an identified value (default {BOX_STANDARD_ERRORS:g})",
    )  # fmt: skip


def box_from(args, settings, nominal, beta_deg: float):
    """The distribution ``--box-from`` names (None without it): refused with ``--spread`` given."""
    import json

    if getattr(args, "box_from", None) is None:
        return None
    if any(token == "--spread" or token.startswith("--spread=") for token in getattr(args, "argv", ())):
        raise UsageError("--box-from sets the box; drop --spread")
    if not (math.isfinite(args.box_k) and args.box_k > 0):
        raise UsageError(f"--box-k must be a positive number of standard errors, got {args.box_k:g}")
    try:
        with open(args.box_from, encoding="utf-8") as f:
            record = json.load(f)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UsageError(f"--box-from {args.box_from!r}: not a readable identify.json ({exc})") from None
    if not isinstance(record, dict):
        raise UsageError(f"--box-from {args.box_from!r}: not an identify.json (no parameters)")
    return plant_package(settings).distributions.box_from(record, args.box_k, beta_deg, nominal=nominal)


def plant_package(settings):
    """The registered plant's package that the merged settings name (``--model``, the robot
    file's ``model``, else the default): its ``scenarios``, ``plots``, ``animation``,
    ``reproduce`` and ``conditions`` modules are what the commands call."""
    from hoopjax import plants

    return plants.load(settings.model or DEFAULT_PLANT)


def load_any_run(path: str):
    """(plant package, arrays, config) of a run written by ``simulate``: the plant its config
    names (runs written before plants had names are the hoop's)."""
    import json

    import numpy as np

    from hoopjax import plants

    try:
        with np.load(path, allow_pickle=False) as data:
            config = json.loads(str(data["config"])) if "config" in data.files else {}
    except Exception:  # the plant's own reader gives the precise message
        config = {}
    plant = plants.load(config.get("model", DEFAULT_PLANT) if isinstance(config, dict) else DEFAULT_PLANT)
    arrays, config = plant.animation.load_run(path)
    return plant, arrays, config


def nominal_model(settings):
    """The controller's model: the plant's actuator preset with the robot file's [plant] values."""
    return plant_package(settings).nominal_model(settings.actuator, settings.plant)


def loop_gains(args):
    """The PID's gains of a command that runs the loop; refused for the LQI, which has none."""
    if args.controller != "pid" and args.gains is not None:
        raise UsageError(f"--gains sets the PID's gains; the {args.controller.upper()} controller has none "
                         "(it is designed from the nominal model)")  # fmt: skip
    return parse_gains(args.gains or GAINS_TEXT)


def plant_scale(args) -> float:
    """The scale of the true plant's masses and inertias: as given, else the paper's model error,
    or none for a robot file (which describes the robot as it is)."""
    if args.plant_scale is not None:
        return args.plant_scale
    return 1.0 if args.robot else PAPER_PLANT_SCALE


def scenario_kwargs(args) -> dict:
    settings, hardware, dt = resolve_hardware(args, PAPER_DT)
    return dict(
        beta_deg=args.beta_deg,
        plant_overrides=parse_plant(args.plant),
        plant_scale=plant_scale(args),
        actuator=settings.actuator or ACTUATORS[0],
        nominal_overrides=settings.plant,
        gains=loop_gains(args),
        T=args.T,
        dt=dt,
        hardware=hardware,
        controller=args.controller,
    ), settings


def dtype_of(args):
    if args.x64:
        import jax

        jax.config.update("jax_enable_x64", True)
        return "float64"
    return None
