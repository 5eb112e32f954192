"""The problem argument group of every command that runs the loop: the model, the true
plant, the controller and its gains, the horizon and step, the precision; and their
resolution (one place for each default, read from the plant's JAX-free defaults).

The flags and their defaults are those of the plant the command line names (``--model``, or the
robot file's ``model``; :func:`chosen_model`, the parser's first pass): each function takes that
plant's ``defaults`` module (:func:`hoopjax.plants.defaults`)."""

from __future__ import annotations

import argparse
import math

from hoopjax.cli._errors import UsageError
from hoopjax.cli._hardware import add_hardware_options, hardware_settings, resolve_hardware
from hoopjax.cli._parse import GAINS_TEXT, parse_gains, parse_plant, seed_value
from hoopjax.plants import DEFAULT_PLANT, names


def chosen_model(argv) -> str:
    """The plant a command line names: ``--model``'s value, else its robot file's ``model``, else
    the default (unreadable or unknown ones fall back to the default, and the full parse then
    says what is wrong with them)."""
    import contextlib
    import io

    pre = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    pre.add_argument("--model")
    pre.add_argument("--robot")
    try:  # a flag without its value: the full parse says so, in one line
        with contextlib.redirect_stderr(io.StringIO()):
            known, _ = pre.parse_known_args([a for a in argv if a not in ("-h", "--help")])
    except SystemExit:
        return DEFAULT_PLANT
    model = known.model
    if model is None and known.robot:
        import tomllib

        try:
            with open(known.robot, "rb") as f:
                model = tomllib.load(f).get("model")
        except (OSError, ValueError):
            model = None
    return model if isinstance(model, str) and model in names() else DEFAULT_PLANT


def add_model_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--model", choices=names(), default=None,
        help=f"the robot, by its registered name (default {DEFAULT_PLANT}, or the robot file's model)",
    )  # fmt: skip


def add_controller_option(p: argparse.ArgumentParser, defaults) -> None:
    p.add_argument(
        "--controller", choices=defaults.CONTROLLERS, default=defaults.CONTROLLERS[0],
        help="geometric PID (with --gains) or LQI designed for the same model (default pid)",
    )  # fmt: skip


def add_gains_option(p: argparse.ArgumentParser, required: bool = False) -> None:
    p.add_argument(
        "--gains", default=None, required=required, metavar="KP,KD,KI",
        help="kp,kd,ki of the PID" + ("" if required else f" (default {GAINS_TEXT})"),
    )  # fmt: skip


def add_actuator_option(p: argparse.ArgumentParser, defaults) -> None:
    actuators = defaults.ACTUATORS
    p.add_argument("--actuator", choices=actuators, default=None, help=f"the {defaults.NAME}'s actuator "
                   f"(default {actuators[0]})")  # fmt: skip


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


def add_incline_options(p: argparse.ArgumentParser, defaults) -> None:
    """``--beta-deg`` (and the sphere's ``--psi-deg``): the scenario's incline, unknown to the controller."""
    for name, value in defaults.INCLINE_DEG.items():
        p.add_argument(f"--{name}-deg", type=float, default=value,
                       help=f"{defaults.INCLINE_HELP[name]} in degrees (default {value:g})")  # fmt: skip


def add_scenario_options(p: argparse.ArgumentParser, defaults, precision: bool = True) -> None:
    """Model, incline, true plant, actuator, controller, horizon, step, precision (``--x64``,
    unless the command has its own) and hardware, with ``defaults``' values."""
    add_model_option(p)
    add_incline_options(p, defaults)
    units = ",".join(f"{name}={unit.upper().replace(' ', '*')}"
                     for name, unit in defaults.PARAMETER_UNITS.items())  # fmt: skip
    p.add_argument(
        "--plant", default=None, metavar="NAME=VALUE,...",
        help=f"true-plant parameters in SI units: {units} (default: the nominal model, masses and inertias x "
        "--plant-scale)",
    )  # fmt: skip
    scale = defaults.SCENARIO_PLANT_SCALE
    why = ", the paper's model error" if scale != 1 else ""
    p.add_argument(
        "--plant-scale", type=float, default=None,
        help=f"multiply the {', '.join(defaults.SCALED_FIELDS)} not given with --plant (default "
        f"{scale:g}{why}; 1 with --robot: a robot file is that robot)",
    )  # fmt: skip
    add_actuator_option(p, defaults)
    add_gains_option(p)
    add_controller_option(p, defaults)
    p.add_argument(
        "--T", type=float, default=defaults.SCENARIO_T,
        help=f"horizon in seconds (default {defaults.SCENARIO_T:g})",
    )  # fmt: skip
    add_step_option(p, defaults.SCENARIO_DT)
    if precision:
        add_x64_option(p)
    add_hardware_options(p, defaults)


def add_box_from_options(p: argparse.ArgumentParser, defaults) -> None:
    """``--box-from``: the box of an identification instead of +-spread of nominal (for a plant
    whose folder has an identification; another plant's command line has no such flag)."""
    from hoopjax import plants

    if not plants.provides(defaults.NAME, "identification"):
        p.set_defaults(box_from=None, box_k=None)
        return
    p.add_argument(
        "--box-from", default=None, metavar="DIR/identify.json",
        help="the box of what an identification left uncertain: each identified plant parameter "
        "within --box-k standard errors, the others at the robot's values (default: +-spread)",
    )  # fmt: skip
    k = defaults.BOX_STANDARD_ERRORS
    p.add_argument(
        "--box-k", type=float, default=k, metavar="K",
        help=f"standard errors on either side of an identified value (default {k:g})",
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


def plant_package(settings, needs: str | None = None, command: str = ""):
    """The registered plant's package that the merged settings name (``--model``, the robot
    file's ``model``, else the default): its ``scenarios``, ``plots``, ``animation``,
    ``reproduce`` and ``conditions`` modules are what the commands call. ``needs``: an optional
    module of the folder (``identification``, ``export``) that ``hoopjax COMMAND`` needs,
    refused in one line where the plant has none."""
    from hoopjax import plants

    name = settings.model or DEFAULT_PLANT
    if needs is not None and not plants.provides(name, needs):
        takes = ", ".join(n for n in names() if plants.provides(n, needs))
        raise UsageError(f"the {name} has no {needs} module, so hoopjax {command} does not take it "
                         f"(it takes: {takes})")  # fmt: skip
    return plants.load(name)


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


def plant_scale(args, defaults) -> float:
    """The scale of the true plant's masses and inertias: as given, else the plant's scenario
    default (the hoop's: the paper's model error), or none for a robot file (which describes the
    robot as it is)."""
    if args.plant_scale is not None:
        return args.plant_scale
    return 1.0 if args.robot else defaults.SCENARIO_PLANT_SCALE


def scenario_kwargs(args) -> dict:
    """The keyword arguments of the plant's ``scenarios.paper_scenario``, and the merged settings."""
    from hoopjax import plants

    settings = hardware_settings(args)
    defaults = plants.defaults(settings.model or DEFAULT_PLANT)
    settings, hardware, dt = resolve_hardware(args, defaults.SCENARIO_DT, settings)
    return dict(
        **{f"{name}_deg": getattr(args, f"{name}_deg") for name in defaults.INCLINE_DEG},
        plant_overrides=parse_plant(args.plant, defaults),
        plant_scale=plant_scale(args, defaults),
        actuator=settings.actuator or defaults.ACTUATORS[0],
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
