"""``hoopjax identify``: a robot's parameters from its logs (:mod:`hoopjax.identify`)."""

from __future__ import annotations

import math

from hoopjax.cli._devices import add_device_options, configure_devices, distributed_options
from hoopjax.cli._errors import UsageError, warn
from hoopjax.cli._hardware import add_hardware_options, hardware_settings
from hoopjax.cli._outputs import output_dir
from hoopjax.cli._parse import count_value, parse_pairs, parse_plant, seed_value
from hoopjax.cli._problem import add_actuator_option, add_model_option, add_progress_option, plant_package


def _delay_value(text: str):
    if text == "auto":
        return "auto"
    try:
        value = int(text)
    except ValueError:
        raise UsageError(f"--delay takes a whole number of rows or 'auto', got {text!r}") from None
    if value < 0:
        raise UsageError(f"--delay must not be negative, got {value}")
    return value


def register(sub, helpers) -> None:
    from hoopjax.identify.defaults import DEFAULT_MAX_DELAY, DEFAULT_PARAMS, DEFAULT_SEGMENT, DEFAULT_STARTS

    p = sub.add_parser(
        "identify",
        help="identify a robot's parameters from its logs, with standard errors and 95 %% intervals",
        description="Fit the named parameters to the logs' measured channels under their logged commands "
        "(multiple shooting, Levenberg-Marquardt with forward-mode Jacobians); write identify.json, the "
        "identified robot.toml and figures into --out.",
    )
    p.add_argument("logs", nargs="+", metavar="LOG", help="logs (.csv or .npz: t, tau and measured channels)")
    p.add_argument(
        "--params",
        default=DEFAULT_PARAMS,
        metavar="NAMES",
        help=f"comma-separated parameters to estimate (default {DEFAULT_PARAMS}); the others stay at the "
        "robot's values",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    add_model_option(p)
    add_actuator_option(p, helpers.defaults)
    p.add_argument(
        "--beta-deg",
        type=float,
        default=0.0,
        help="the incline in degrees, its start when estimated (default 0)",
    )
    p.add_argument(
        "--plant",
        default=None,
        metavar="NAME=VALUE,...",
        help="start values of the plant's parameters (default the robot file's [plant])",
    )
    p.add_argument(
        "--channels",
        default=None,
        metavar="NAMES",
        help="the measured channels fitted (default every channel of the plant the logs have)",
    )
    p.add_argument(
        "--segment",
        type=float,
        default=DEFAULT_SEGMENT,
        metavar="S",
        help=f"multiple-shooting segment length in seconds (default {DEFAULT_SEGMENT:g})",
    )
    p.add_argument(
        "--delay",
        type=_delay_value,
        default=0,
        metavar="ROWS|auto",
        help="rows by which the logged command reaches the robot late (default 0: the log holds the "
        f"command applied from its row, as hoopjax's logs do); auto: the best of 0..{DEFAULT_MAX_DELAY}",
    )
    p.add_argument(
        "--starts",
        type=count_value,
        default=DEFAULT_STARTS,
        help=f"fits from the robot's values and perturbed starts; the best kept (default {DEFAULT_STARTS})",
    )
    p.add_argument("--seed", type=seed_value, default=0, help="seed of the perturbed starts (default 0)")
    p.add_argument(
        "--validate",
        nargs="+",
        default=None,
        metavar="LOG",
        help="score the identified model's prediction on logs not used for the fit (default none)",
    )
    p.add_argument("--no-figure", action="store_true", help="write no figures")
    add_progress_option(p)
    add_device_options(p)
    add_hardware_options(p, helpers.defaults, timing=False)
    p.set_defaults(run=run)


def robot_system(settings, plant, beta_deg: float, plant_text: str | None = None):
    """The closed loop a fit or a design starts from: the robot as its file describes it (its
    [plant] and the ``--plant`` values, on the ``beta_deg`` incline, through its actuator and
    friction); the controller, sampling and sensors play no part."""
    import dataclasses

    from hoopjax import robot

    loop_only = {
        name: None
        for name in ("control_rate", "delay", "noise", "encoder_counts", "velocity", "velocity_filter")
    }
    hardware = robot.resolve(dataclasses.replace(settings, **loop_only), plant.defaults.PAPER_DT)
    overrides = {**(settings.plant or {}), **parse_plant(plant_text, plant.defaults)}
    scenario = plant.scenarios.paper_scenario(
        "fixed_point",
        beta_deg=beta_deg,
        plant_overrides=overrides,
        plant_scale=1.0,
        actuator=settings.actuator or plant.defaults.ACTUATORS[0],
        nominal_overrides=settings.plant,
        hardware=hardware,
    )
    return scenario.system


def _identified_settings(settings, result, plant):
    """The robot file's settings with the fitted values (held ones at the file's) written in."""
    import dataclasses

    from hoopjax.identify import MOTOR_PARAMETERS

    fitted = result.system
    tables = {
        "plant": dict(settings.plant or {}),
        "friction": dict(settings.friction or {}),
        "motor": dict(settings.motor or {}),
    }
    for name in plant.defaults.PARAMETER_UNITS:
        if name != "g":
            tables["plant"][name] = float(getattr(fitted.plant.params, name))
    for e in result.estimates:
        if e.name in plant.defaults.FRICTION_FIELDS:
            tables["friction"][e.name] = float(getattr(fitted.friction, e.name))
        elif e.name in MOTOR_PARAMETERS:
            tables["motor"][e.name] = float(getattr(fitted.actuator, e.name))
    return dataclasses.replace(
        settings, **{k: (v or None) for k, v in tables.items()}, robot_file=None, motor_file=None
    )


def run(args) -> int:
    import json
    import pathlib

    if distributed_options(args):
        raise UsageError("identify runs in one process: drop --coordinator, --num-processes and --process-id")
    configure_devices(args)  # the segments are split over the devices
    import jax

    from hoopjax import __version__, logs, robot
    from hoopjax._io import ResultFiles, rounded
    from hoopjax.identify import identify, prediction_error

    out = output_dir(args.out)
    ResultFiles.ensure_free(out, "identify")
    for path in [*args.logs, *(args.validate or [])]:
        if pathlib.Path(path).resolve() == out.resolve() or str(pathlib.Path(path).resolve()).startswith(
            str(out.resolve() / ".hoopjax-results")
        ):
            raise UsageError(f"the log {path!r} lies in the output folder's results; copy it out first")
    names = [n.strip() for n in args.params.split(",") if n.strip()]
    if not names:
        raise UsageError("--params needs at least one parameter name")
    if not (math.isfinite(args.segment) and args.segment > 0):
        raise UsageError(f"--segment must be a positive number of seconds, got {args.segment:g}")
    if not (math.isfinite(args.beta_deg) and abs(args.beta_deg) < 90):
        raise UsageError(f"--beta-deg must lie within (-90, 90), got {args.beta_deg:g}")
    jax.config.update("jax_enable_x64", True)  # the normal equations square the condition number
    settings = hardware_settings(args)
    plant = plant_package(settings, "identification", "identify")
    table = robot.tables(settings.model)
    channels = None if args.channels is None else tuple(c.strip() for c in args.channels.split(","))
    fit_logs = [logs.read_log(path) for path in args.logs]
    validation = [logs.read_log(path) for path in args.validate or []]
    for log in (*fit_logs, *validation):
        logs.check_columns(log, table["noise"], plant.defaults.COMMAND_COLUMNS)
        logs.check_ranges(log, plant.defaults.LOG_LIMITS)
    noise = parse_pairs(args.noise, "--noise", table["noise"]) if args.noise else dict(settings.noise or {})
    system = robot_system(settings, plant, args.beta_deg, args.plant)

    def progress(iteration, cost):
        if not args.no_progress:
            print(f"  iteration {iteration}: cost {cost:.6g}", flush=True)

    result = identify(
        system,
        plant,
        fit_logs,
        names,
        channels=channels,
        segment=args.segment,
        delay=args.delay,
        noise={c: v for c, v in noise.items() if channels is None or c in channels} or None,
        encoder_counts=settings.encoder_counts,
        starts=args.starts,
        seed=args.seed,
        on_progress=progress,
    )
    units = plant.defaults.CHANNEL_UNITS
    parameters = {e.name: e.as_dict() for e in result.estimates}
    record = {
        "parameters": parameters,
        "correlation": {
            "order": [e.name for e in result.estimates],
            "matrix": [
                [None if not math.isfinite(x) else x for x in row] for row in result.correlation.tolist()
            ],
        },
        "confounded": list(result.confounded),
        "determined_combinations": list(result.combinations),
        "channels": {
            c: {
                "unit": units.get(c, ""),
                "residual_rms": result.residual_rms[c],
                "noise": result.noise[c],
                "noise_from": result.noise_source[c],
            }
            for c in result.channels
        },
        "cost": result.cost,
        "residual_variance_scale": result.scale,
        "degrees_of_freedom": result.degrees_of_freedom,
        "iterations": result.iterations,
        "starts": list(result.starts),
        "delay_rows": result.delay,
        "delay_costs": {str(k): v for k, v in result.delay_costs.items()} or None,
        "segment_rows": result.segment_rows,
        "segments": result.problem.segments.count,
        "wall_time_s": result.wall_time_s,
        "definitions": {
            "value": "the estimate, in its unit; null where the logs cannot determine it",
            "std_error": "standard error from the Gauss-Newton information and the fitted residual variance",
            "ci95": "95 % interval (normal approximation, in log coordinates for positive parameters)",
            "identifiable": "false: the logs determine only a combination with other parameters (confounded)",
            "cost": "half the sum of squared residuals, each in units of its channel's noise (1)",
            "residual_rms": "root-mean-square of measured minus predicted, in the channel's unit",
            "noise": "the standard deviation each channel was weighted by (given, or from the residuals)",
        },
        "config": {
            "command": "identify",
            "model": plant.NAME,
            "logs": [str(p) for p in args.logs],
            "params": names,
            "channels": list(result.channels),
            "segment_s": args.segment,
            "delay": args.delay,
            "starts": args.starts,
            "seed": args.seed,
            "beta_deg": args.beta_deg,
            "robot": settings.robot_file,
            "dtype": "float64",
            "hoopjax_version": __version__,
        },
    }
    if validation:
        record["validation"] = {
            "logs": [str(p) for p in args.validate],
            "prediction_rms_identified": prediction_error(result, plant, validation),
            "prediction_rms_start": prediction_error(result, plant, validation, system),
            "definition": "RMS of measured minus predicted per channel, each segment from its fitted "
            "initial state, the parameters as identified or as the robot file gives them",
        }
    identified_settings = _identified_settings(settings, result, plant)
    header = (
        f"Identified by hoopjax {__version__} from {', '.join(pathlib.Path(p).name for p in args.logs)}"
        f" (identify.json beside this file)."
    )
    comments = {
        f"plant.{e.name}": "identified"
        for e in result.estimates
        if e.identifiable and e.name in plant.defaults.PARAMETER_UNITS
    }
    for group in result.confounded:
        for name in group["parameters"]:
            comments[f"plant.{name}"] = (
                "not separately identifiable: with the others of "
                + ", ".join(group["parameters"])
                + " it reproduces the logs"
            )
    toml_text = robot.to_toml(identified_settings, comments, header)
    title = f"{plant.NAME}: {', '.join(pathlib.Path(p).name for p in args.logs)}"
    with ResultFiles(out, "identify") as files:
        files.write_bytes("identify.json", (json.dumps(rounded(record), indent=2) + "\n").encode())
        files.write_bytes("robot.toml", toml_text.encode())
        if not args.no_figure:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt

            from hoopjax.identify._plots import fit_figure, intervals_figure

            for name, fig in (
                ("fit.png", fit_figure(result, fit_logs, units, title)),
                ("intervals.png", intervals_figure(result, title)),
            ):
                files.savefig(fig, name, dpi=120)
                plt.close(fig)
    _report(result, record, out, args.no_figure)
    return 0


def _report(result, record, out, no_figure: bool) -> None:
    for e in result.estimates:
        if e.identifiable:
            lo, hi = e.ci95
            print(
                f"{e.name} = {e.value:.5g} {e.unit} (std error {e.std_error:.2g}; 95 % [{lo:.5g}, {hi:.5g}]; "
                f"start {e.start:.5g})"
            )
        else:
            print(f"{e.name}: not identifiable" + (" (held at the robot's value)" if e.held else ""))
    for group in result.confounded:
        combos = [c["combination"] for c in result.combinations]
        warn(
            f"the logs cannot separate {', '.join(group['parameters'])}"
            + (f": they determine only {', '.join(combos)}" if combos else "")
        )
    for c in result.combinations:
        print(f"  {c['combination']} = {c['value']:.5g} {c['unit']} (std error {c['std_error']:.2g})")
    rms = ", ".join(f"{c} {record['channels'][c]['residual_rms']:.3g}" for c in result.channels)
    print(
        f"residual RMS: {rms}; cost {result.cost:.6g}, {result.iterations} iterations, delay "
        f"{result.delay} rows, {result.wall_time_s:.3g} s"
    )
    if "validation" in record:
        v = record["validation"]
        print(
            "validation RMS (identified / robot file's): "
            + ", ".join(
                f"{c} {v['prediction_rms_identified'][c]:.3g} / {v['prediction_rms_start'][c]:.3g}"
                for c in v["prediction_rms_identified"]
            )
        )
    figures = "" if no_figure else f", {out / 'fit.png'} and {out / 'intervals.png'}"
    print(f"wrote {out / 'identify.json'}, {out / 'robot.toml'}{figures}")
