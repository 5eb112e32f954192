"""``hoopjax simulate``: one closed-loop scenario, saved as .npz with its figure."""

from __future__ import annotations

import math

from hoopjax.cli._errors import UsageError, warn
from hoopjax.cli._outputs import output_file
from hoopjax.cli._problem import (
    add_scenario_options,
    add_seed_option,
    dtype_of,
    plant_package,
    scenario_kwargs,
)


def register(sub, helpers) -> None:
    d = helpers.defaults
    p = sub.add_parser("simulate", help="simulate one closed-loop scenario and save it as .npz")
    p.add_argument(
        "--scenario",
        choices=d.SCENARIOS,
        default=d.SCENARIOS[0],
        help=f"the {d.NAME}'s reference: {', '.join(d.SCENARIOS)} (default {d.SCENARIOS[0]})",
    )
    add_scenario_options(p, d)
    # None: not given (the paper's horizon, or a replayed log's span); resolved in run().
    p.set_defaults(T=None)
    add_seed_option(p, "seed of the sensor noise")
    p.add_argument(
        "--omega-a-limit", type=float, default=100.0, metavar="RAD/S",
        help="freeze and flag the run when |omega_a| exceeds this (default 100; inf: never)",
    )  # fmt: skip
    p.add_argument(
        "--no-figure", action="store_true",
        help="write only the .npz (default: also its figure, the same name with .png)",
    )  # fmt: skip
    p.add_argument(
        "--x0", default=None, metavar="NAME=VALUE,...",
        help=f"initial state components, SI units: {', '.join(d.INITIAL_STATE)} (default: the scenario's; "
        "from rest with --commands)",
    )  # fmt: skip
    p.add_argument(
        "--commands", default=None, metavar="LOG.csv",
        help=f"replay the log's command column{'s' * (len(d.COMMAND_COLUMNS) > 1)} "
        f"({', '.join(d.COMMAND_COLUMNS)}, N m) open loop, each command held to the next row, over "
        "the log's span or the first --T s of it (docs/identification.md); no controller, sensors or "
        "delay (default: the closed loop)",
    )  # fmt: skip
    p.add_argument("--out", required=True, help="output .npz file (and its figure, .png beside it)")
    p.set_defaults(run=run)


def initial_state(plant, text, default):
    """The initial state ``default`` with the ``--x0`` components set (the plant's
    ``defaults.INITIAL_STATE`` names, through its ``scenarios.with_initial``)."""
    from hoopjax.cli._parse import parse_pairs

    return plant.scenarios.with_initial(default, parse_pairs(text, "--x0", plant.defaults.INITIAL_STATE))


def replay_scenario(scenario, log_path: str, x0_text, settings, T=None):
    """``scenario`` with its controller replaced by the log's commands, held each step, from rest
    (or ``--x0``) over the log's span (or the first ``T`` s of it); the robot's sampling, delay
    and sensors left out."""
    import dataclasses

    import numpy as np

    from hoopjax import logs, robot
    from hoopjax.core import CommandReplay, sampled

    plant = plant_package(settings)
    log = logs.read_log(log_path)
    columns = logs.check_columns(log, robot.tables(settings.model)["noise"], plant.defaults.COMMAND_COLUMNS)
    logs.check_ranges(log, plant.defaults.LOG_LIMITS)
    commands = (
        np.stack([log.columns[c] for c in columns], axis=-1) if len(columns) > 1 else log.columns[columns[0]]
    )
    hardware = scenario.hardware
    if hardware.timing.sampled or hardware.sensors is not None:
        warn("--commands replays the log open loop: the control rate, delay and sensors are left out")
    dt = scenario.dt
    t = log.t - log.t[0]
    controller = CommandReplay(times=t, commands=commands, half_step=0.5 * dt)
    system = dataclasses.replace(scenario.system, controller=controller).with_hardware(
        dataclasses.replace(hardware, timing=sampled(1.0 / dt, dt), sensors=None)
    )
    span = float(t[-1])
    if T is not None and T > span:
        raise UsageError(f"--T {T:g} s is longer than the log, which covers {span:g} s")
    x0 = initial_state(plant, x0_text, plant.scenarios.at_rest())
    return dataclasses.replace(scenario, system=system, x0=x0, T=span if T is None else T)


def run(args) -> int:
    import json

    import numpy as np

    from hoopjax import __version__, robot
    from hoopjax._io import atomic_savez
    from hoopjax.core import NONFINITE_START_MESSAGE, nonfinite_from_the_start
    from hoopjax.simulation import STATUS_NAMES

    out = output_file(args.out, "--out", suffix=".npz")
    dtype = dtype_of(args)
    given_T = args.T
    kwargs, settings = scenario_kwargs(args)
    plant = plant_package(settings)
    if args.T is None:
        args.T = kwargs["T"] = plant.defaults.SCENARIO_T
    scenario = plant.scenarios.paper_scenario(args.scenario, **kwargs)
    if args.commands is not None:
        if args.gains is not None or args.controller != "pid":
            raise UsageError("--commands replays the log open loop: it takes no --gains or --controller")
        scenario = replay_scenario(scenario, args.commands, args.x0, settings, given_T)
    elif args.x0 is not None:
        import dataclasses

        scenario = dataclasses.replace(scenario, x0=initial_state(plant, args.x0, scenario.x0))
    if math.isnan(args.omega_a_limit) or args.omega_a_limit <= 0:
        raise UsageError(f"--omega-a-limit must be positive, got {args.omega_a_limit:g}")
    trajectory = scenario.run(dtype=dtype, seed=args.seed, omega_a_limit=args.omega_a_limit)
    m = trajectory.metrics
    if nonfinite_from_the_start(m.status, m.failure_time, scenario.dt):
        raise UsageError(NONFINITE_START_MESSAGE)
    described = scenario.describe()
    if args.commands is not None:
        described["commands"] = str(args.commands)
    config = {"command": "simulate", "model": plant.NAME, "scenario": args.scenario, **described,
              "seed": args.seed,
              "omega_a_limit": args.omega_a_limit,
              "hardware": robot.describe(settings, scenario.hardware, scenario.dt),
              "dtype": "float64" if args.x64 else "float32", "hoopjax_version": __version__}  # fmt: skip
    metrics = {f"metric_{k}": np.asarray(v) for k, v in trajectory.metrics.arrays().items()}
    arrays = plant.scenarios.to_npz_dict(trajectory)
    atomic_savez(out, **arrays, **metrics, config=np.asarray(json.dumps(config)))
    figure = None
    if not args.no_figure:
        figure = out.with_suffix(".png")
        plant.plots.save(arrays, config, plant.plots.metrics_of(metrics), figure)
    status = int(m.status)
    settling = float(m.settling_time)
    if status:
        settled = f"none (the run failed at t = {float(m.failure_time):.4g} s; ISE up to then)"
    else:
        settled = f"{settling:.4g} s" if math.isfinite(settling) else "never (within the run)"
    print(
        f"ISE {float(m.ise):.4g} m^2 s, settling time {settled}"
        + f", peak position {float(m.peak_position):.4g} m at {float(m.peak_time):.4g} s, "
        f"max |tau| {float(m.max_abs_tau):.4g} N m, max |omega_a| {float(m.max_abs_omega_a):.4g} rad/s, "
        f"status: {STATUS_NAMES[status]}"
    )
    if status:
        when = float(m.failure_time)
        warn(f"rollout stopped at t = {when:g} s ({STATUS_NAMES[status]}); states after it are frozen")
    print(f"wrote {out} ({trajectory.t.shape[0]} samples)" + (f" and {figure}" if figure else ""))
    return 0
