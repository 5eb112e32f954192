"""``hoopjax excite``: a command sequence to play on the robot for identification
(:mod:`hoopjax.identify._excite`), D-optimal for the chosen parameters."""

from __future__ import annotations

import math

from hoopjax.cli._errors import UsageError
from hoopjax.cli._hardware import add_hardware_options, hardware_settings
from hoopjax.cli._outputs import output_file
from hoopjax.cli._parse import count_value, parse_pairs, seed_value
from hoopjax.cli._problem import add_actuator_option, add_model_option, add_progress_option, plant_package


def register(sub, helpers) -> None:
    from hoopjax.identify.defaults import (
        DEFAULT_EXCITE_RATE,
        DEFAULT_EXCITE_T,
        DEFAULT_HARMONICS,
        DEFAULT_PARAMS,
        DEFAULT_TRAVEL_LIMIT,
    )

    p = sub.add_parser(
        "excite",
        help="design a command sequence that identifies the chosen parameters best (D-optimal), as a log",
        description="Maximize log det of the information about --params of an open-loop log from rest, "
        "within the torque limit and a travel limit, by gradient through the simulator; write it as a "
        "log-shaped CSV (t, tau) and compare it with a chirp and a PRBS of the same amplitude.",
    )
    p.add_argument(
        "--out", required=True, metavar="FILE.csv", help="the command sequence (and FILE.json beside)"
    )
    p.add_argument(
        "--params",
        default=DEFAULT_PARAMS,
        metavar="NAMES",
        help=f"the parameters to identify (default {DEFAULT_PARAMS})",
    )
    p.add_argument(
        "--T", type=float, default=DEFAULT_EXCITE_T, help=f"seconds (default {DEFAULT_EXCITE_T:g})"
    )
    p.add_argument(
        "--rate",
        type=float,
        default=None,
        metavar="HZ",
        help=f"command rate (default the robot's control rate, else {DEFAULT_EXCITE_RATE:g})",
    )
    p.add_argument(
        "--travel-limit",
        type=float,
        default=DEFAULT_TRAVEL_LIMIT,
        metavar="M",
        help=f"largest |o| the robot may roll from its start (default {DEFAULT_TRAVEL_LIMIT:g} m)",
    )
    p.add_argument(
        "--harmonics",
        type=count_value,
        default=DEFAULT_HARMONICS,
        help=f"frequencies of the multisine, 0.3-5 Hz (default {DEFAULT_HARMONICS})",
    )
    p.add_argument("--iters", type=count_value, default=150, help="Adam iterations (default 150)")
    p.add_argument("--seed", type=seed_value, default=0, help="seed of the start and the PRBS (default 0)")
    add_model_option(p)
    add_actuator_option(p, helpers.defaults)
    p.add_argument("--beta-deg", type=float, default=0.0, help="the floor's incline in degrees (default 0)")
    add_progress_option(p)
    add_hardware_options(p, helpers.defaults, timing=False)
    p.set_defaults(run=run)


def run(args) -> int:
    import json

    import jax
    import numpy as np

    from hoopjax import __version__, robot
    from hoopjax._io import atomic_write_bytes, rounded
    from hoopjax.cli._identify import robot_system
    from hoopjax.identify import resolve_parameters
    from hoopjax.identify._excite import HIGHEST_FREQUENCY, chirp, design, information, prbs, predicted_errors
    from hoopjax.identify.defaults import DEFAULT_EXCITE_RATE

    out = output_file(args.out, "--out", suffix=".csv")
    for flag, value in (("--T", args.T), ("--travel-limit", args.travel_limit)):
        if not (math.isfinite(value) and value > 0):
            raise UsageError(f"{flag} must be positive, got {value:g}")
    if not (math.isfinite(args.beta_deg) and abs(args.beta_deg) < 90):
        raise UsageError(f"--beta-deg must lie within (-90, 90), got {args.beta_deg:g}")
    jax.config.update("jax_enable_x64", True)
    settings = hardware_settings(args)
    if settings.torque_limit is None:
        raise UsageError("excite needs the torque limit the design must keep within: give --torque-limit")
    rate = args.rate if args.rate is not None else (settings.control_rate or DEFAULT_EXCITE_RATE)
    if not (math.isfinite(rate) and 0 < rate <= robot.MAX_CONTROL_RATE):
        raise UsageError(f"--rate must lie in (0, {robot.MAX_CONTROL_RATE:g}] Hz, got {rate:g}")
    rows = round(args.T * rate)
    if rate < 4 * HIGHEST_FREQUENCY:
        raise UsageError(
            f"--rate {rate:g} Hz is too slow for the multisine's {HIGHEST_FREQUENCY:g} Hz: "
            f"give at least {4 * HIGHEST_FREQUENCY:g} Hz"
        )
    plant = plant_package(settings, "identification", "excite")
    table = robot.tables(settings.model)
    names = [n.strip() for n in args.params.split(",") if n.strip()]
    if not names:
        raise UsageError("--params needs at least one parameter name")
    noise = parse_pairs(args.noise, "--noise", table["noise"]) if args.noise else dict(settings.noise or {})
    system = robot_system(settings, plant, args.beta_deg)
    parameters, system = resolve_parameters(plant, names, system)
    channels = tuple(table["noise"])
    defaults = plant.identification.DEFAULT_NOISE
    sigma = np.array([noise.get(c, defaults[c]) for c in channels])
    x0 = plant.identification.guess_state({}, {}, system.plant)
    step = float(plant.defaults.PAPER_DT)
    substeps = max(1, math.ceil(1.0 / (rate * step) - 1e-9))
    torque_limit = float(settings.torque_limit)

    def progress(i, logdet, travel):
        if not args.no_progress and (i % 10 == 0 or i == args.iters - 1):
            print(f"  iteration {i}: log det {logdet:.4g}, max |o| {travel:.3g} m", flush=True)

    designed, history, within = design(
        system,
        parameters,
        channels,
        sigma,
        x0,
        rows=rows,
        rate=rate,
        torque_limit=torque_limit,
        travel_limit=args.travel_limit,
        harmonics=args.harmonics,
        iterations=args.iters,
        seed=args.seed,
        substeps=substeps,
        on_iteration=progress,
    )
    durations = np.full(rows, 1.0 / rate)
    signals = {
        "designed": designed,
        "chirp": chirp(rows, rate, torque_limit),
        "prbs": prbs(rows, rate, torque_limit, args.seed),
    }
    scored = {}
    for label, u in signals.items():
        F, travel = information(system, parameters, channels, sigma, x0, u, durations, substeps)
        errors = predicted_errors(F)
        scored[label] = {
            "log_det": float(np.linalg.slogdet(np.asarray(F))[1]),
            "max_travel_m": float(np.max(np.abs(np.asarray(travel)))),
            "predicted_std_error": {
                p.name: {
                    "value": float(e) * (p.value_in(system) if p.positive else 1.0),
                    "unit": p.unit,
                    "relative": float(e) if p.positive else None,
                }
                for p, e in zip(parameters, errors, strict=True)
            },
        }
    if not within:
        raise UsageError(
            f"no design kept within --travel-limit {args.travel_limit:g} m (the closest rolled "
            f"{min(h['max_travel'] for h in history):.3g} m): allow more travel, a shorter --T or "
            "a lower --torque-limit"
        )
    from hoopjax.logs import write_log

    t = np.arange(rows) / rate
    comment = (
        f"hoopjax {__version__} excite: D-optimal for {', '.join(names)}; {args.T:g} s at {rate:g} Hz, "
        f"|tau| <= {torque_limit:g} N m, |o| <= {args.travel_limit:g} m; t s, tau N m"
    )
    record = {
        "signals": scored,
        "definitions": {
            "log_det": "log det of the Fisher information about the parameters' coordinates (log for "
            "positive ones) of one open-loop log from rest, channel noise as weights",
            "predicted_std_error": "sqrt of the diagonal of the inverse information, in the parameter's unit "
            "(relative: for a positive parameter, as a fraction of its value)",
            "max_travel_m": "largest |o| of the predicted run (m)",
        },
        "noise": dict(zip(channels, map(float, sigma), strict=True)),
        "history": history,
        "config": {
            "command": "excite",
            "model": plant.NAME,
            "params": names,
            "T": args.T,
            "rate_hz": rate,
            "torque_limit": torque_limit,
            "travel_limit": args.travel_limit,
            "harmonics": args.harmonics,
            "iters": args.iters,
            "seed": args.seed,
            "beta_deg": args.beta_deg,
            "robot": settings.robot_file,
            "hoopjax_version": __version__,
        },
    }
    summary = out.with_suffix(".json")
    write_log(out, t, {"tau": designed}, comment=comment)
    atomic_write_bytes(summary, (json.dumps(rounded(record), indent=2) + "\n").encode())
    for label, entry in scored.items():
        errors = ", ".join(
            f"{name} {v['relative'] * 100:.3g} %"
            if v["relative"] is not None
            else f"{name} {v['value']:.3g} {v['unit']}"
            for name, v in entry["predicted_std_error"].items()
        )
        print(
            f"{label}: log det {entry['log_det']:.4g}, max |o| {entry['max_travel_m']:.3g} m; "
            f"predicted standard errors {errors}"
        )
    print(f"wrote {out} ({rows} rows) and {summary}")
    return 0
