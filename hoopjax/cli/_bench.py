"""``hoopjax bench``: the standard 10,000-rollout throughput workload."""

from __future__ import annotations

import pathlib
import sys

from hoopjax.cli._devices import add_device_options, configure_devices
from hoopjax.cli._errors import UsageError
from hoopjax.cli._hardware import add_hardware_options, hardware_settings
from hoopjax.cli._outputs import atomic_write, output_file
from hoopjax.cli._parse import count_value
from hoopjax.cli._problem import add_progress_option
from hoopjax.plants import DEFAULT_PLANT, names


def register(sub, helpers) -> None:
    p = sub.add_parser("bench", help="time the standard 10,000-rollout workload")
    p.add_argument("--n", type=count_value, default=10_000, help="rollouts (default 10000)")
    p.add_argument("--steps", type=count_value, default=4_000, help="RK4 steps per rollout (default 4000)")
    p.add_argument(
        "--repeats", type=count_value, default=3, help="timed runs; the best is reported (default 3)"
    )
    p.add_argument("--json", default=None, help="also write the result to this file (default: none)")
    add_progress_option(p)
    p.add_argument(
        "--compare", action="store_true",
        help="time the ideal loop and the hardware flags' loop (default: the realistic preset) in one run",
    )  # fmt: skip
    p.add_argument(
        "--model", choices=names(), default=None,
        help=f"the robot (default {DEFAULT_PLANT}); another is timed beside the {DEFAULT_PLANT} in one run",
    )  # fmt: skip
    add_device_options(p)
    add_hardware_options(p, helpers.defaults)
    p.set_defaults(run=run, dt=None)


def run(args) -> int:
    import json

    if args.json is not None:
        output_file(args.json, "--json")
    configure_devices(args)
    from hoopjax import robot
    from hoopjax.bench import (
        BENCH_DT,
        REALISTIC,
        check_memory,
        run_benchmark,
        run_comparison,
        run_model_comparison,
    )
    from hoopjax.simulation import step_for_rate

    settings = hardware_settings(args)
    model = settings.model or DEFAULT_PLANT
    if args.compare and model != DEFAULT_PLANT:
        raise UsageError(f"--compare times the {DEFAULT_PLANT}'s loops; --model {model} is timed beside the "
                         f"{DEFAULT_PLANT} without it")  # fmt: skip
    if model != DEFAULT_PLANT and settings.noise:
        raise UsageError(f"--model {model} is timed beside the {DEFAULT_PLANT} with the same hardware, and "
                         "sensor noise is each plant's own: give no --noise")  # fmt: skip
    if args.compare and settings == type(settings)():
        settings = REALISTIC
    # The standard 0.01 s step, or the largest below it that divides the control period.
    dt = BENCH_DT if settings.control_rate is None else step_for_rate(settings.control_rate, BENCH_DT)
    hardware = robot.resolve(settings, dt)
    check_memory(args.n)
    from tqdm.auto import tqdm

    phases = (args.repeats + 2) * (2 if args.compare or model != DEFAULT_PLANT else 1)
    with tqdm(total=phases, desc="bench", disable=args.no_progress, leave=False, unit="phase") as bar:

        def progress(message):
            bar.set_postfix_str(message)
            if message.startswith("compiling"):
                bar.write(f"bench: {message}", file=sys.stderr)
            bar.update(1)

        options = dict(n=args.n, steps=args.steps, repeats=args.repeats, dt=dt, progress=progress)
        if args.compare:
            result = run_comparison(hardware, **options)
        elif model != DEFAULT_PLANT:
            result = run_model_comparison(model, hardware=hardware, **options)
        else:
            result = run_benchmark(hardware=hardware, **options)
    result["hardware"] = robot.describe(settings, hardware, dt)
    text = json.dumps(result, indent=2)
    print(text)
    if args.json:
        atomic_write(pathlib.Path(args.json), (text + "\n").encode())
    return 0
