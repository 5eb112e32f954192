"""``hoopjax export``: the sampled controller as C99 for the robot, checked against hoopjax."""

from __future__ import annotations

from hoopjax.cli._errors import UsageError, warn
from hoopjax.cli._outputs import output_dir
from hoopjax.cli._problem import add_scenario_options, add_seed_option, plant_package, scenario_kwargs

#: Largest difference from hoopjax's commands the check accepts, relative to the largest command.
TOLERANCE = {"float64": 1e-12, "float32": 1e-5}
#: Position difference (m) of the closed loop run around the C beyond which the runs are said to
#: part: float64's round-off, and for float32 the sweeps' settling tolerance (single-ulp command
#: differences grow to 0.2-1.3 mm over the example robot's 30 s run, docs/export.md).
LOOP_TOLERANCE_M = {"float64": 1e-9, "float32": 1e-2}


def register(sub, helpers) -> None:
    p = sub.add_parser(
        "export",
        help="write the sampled controller as C99 for the robot (and check it against hoopjax)",
        description="Writes hoop_controller.h/.c (C99, no heap, no globals, only <math.h>), "
        "test_vectors.csv, example_main.c and export.json into --out; with a C compiler present, "
        "compiles the C with strict warnings and checks it against hoopjax on the test vectors and in "
        "the closed loop.",
    )
    p.add_argument(
        "--from",
        dest="from_file",
        default=None,
        metavar="DIR/gains.json",
        help="the gains (PID) or K (LQI) of a tuning result, instead of --gains (default: none)",
    )
    p.add_argument(
        "--precision",
        choices=("float64", "float32"),
        default="float64",
        help="the C's arithmetic: double, or float for a microcontroller without a double-precision unit "
        "(default float64)",
    )
    scenarios = helpers.defaults.SCENARIOS
    p.add_argument(
        "--scenario",
        choices=scenarios,
        default=scenarios[0],
        help=f"the closed-loop run the test vectors and the check come from (default {scenarios[0]})",
    )
    add_scenario_options(p, helpers.defaults, precision=False)
    add_seed_option(p, "seed of the sensor noise of the checked run")
    p.add_argument("--no-check", action="store_true", help="do not compile and check the C here")
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(run=run, controller=None)


def _read_report(path: str) -> dict:
    import json

    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except OSError as exc:
        raise UsageError(f"--from {path!r}: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, ValueError) as exc:
        raise UsageError(f"--from {path!r} is not a JSON file: {str(exc).splitlines()[0]}") from None


def _warn_if_tuned_on_other_hardware(report: dict, here: dict) -> None:
    """A tuning result records the hardware it was tuned for; the C's limit and rate should be it."""
    problem = report.get("problem")
    tuned = problem.get("hardware") if isinstance(problem, dict) else None
    if not isinstance(tuned, dict):
        return
    pairs = (
        (
            "torque limit",
            (tuned.get("actuator") or {}).get("torque_limit"),
            here["actuator"]["torque_limit"],
            "N m",
        ),
        ("control rate", tuned.get("control_rate_hz"), here["control_rate_hz"], "Hz"),
    )
    for what, then, now, unit in pairs:
        if then != now:
            warn(f"the gains were tuned with {what} {_quantity(then, unit)}; this controller has "
                 f"{_quantity(now, unit)}")  # fmt: skip


def _quantity(value, unit: str) -> str:
    if value is None:
        return "none"
    return f"{value:g} {unit}" if isinstance(value, float | int) else repr(value)


def _command_line(args) -> str:
    import shlex

    return "hoopjax " + " ".join(shlex.quote(a) for a in args.argv)


def run(args) -> int:
    import dataclasses
    import json
    import tempfile
    from pathlib import Path

    out = output_dir(args.out)
    from hoopjax.utils import ResultFiles

    ResultFiles.ensure_free(out, "export")
    if args.from_file is not None and not args.from_file.strip():
        raise UsageError("--from needs a gains.json file, got ''")
    report = _read_report(args.from_file) if args.from_file is not None else None
    if report is not None and args.gains is not None:
        raise UsageError("--gains and --from both give the controller: give one")
    if args.controller is None:
        args.controller = report.get("controller", "pid") if isinstance(report, dict) else "pid"
    if args.controller not in ("pid", "lqi"):
        raise UsageError(f"--from {args.from_file!r} holds an unknown controller {args.controller!r}")
    if args.precision == "float64":
        import jax

        jax.config.update("jax_enable_x64", True)
    kwargs, settings = scenario_kwargs(args)
    plant = plant_package(settings, "export", "export")
    if settings.control_rate is None:
        raise UsageError(
            "export writes a sampled controller: give its rate (--control-rate HZ, or control_rate "
            "in the robot file)"
        )
    scenario = plant.scenarios.paper_scenario(args.scenario, **kwargs)
    system = scenario.system
    if report is not None:
        try:
            controller = plant.export.controller_from_report(report, args.controller, scenario.model)
        except ValueError as exc:
            raise UsageError(f"--from {args.from_file!r} {exc}") from None
        system = dataclasses.replace(system, controller=controller)
        scenario = dataclasses.replace(scenario, system=system)
    from hoopjax import __version__, robot
    from hoopjax.core import STATUS_NAMES, validate_system
    from hoopjax.export import (
        CLibrary,
        ControllerProgram,
        compile_library,
        compiler_version,
        control_instants,
        example_main,
        find_compiler,
        generate,
        relative_difference,
        test_vectors_csv,
        with_compiled_controller,
    )

    validate_system(system, dt=scenario.dt)
    timing = system.timing
    program = ControllerProgram(
        controller=system.controller,
        actuator=system.actuator,
        plant=system.plant,
        like=system.plant.initial_state(scenario.x0),
        period_steps=timing.period_steps,
        dt=scenario.dt,
        interface=plant.export.interface(args.controller),
        precision=args.precision,
    )
    period = program.period
    if isinstance(report, dict):
        _warn_if_tuned_on_other_hardware(report, robot.describe(settings, system.hardware, scenario.dt))
    made_by = _command_line(args)
    sources = generate(program, made_by, __version__)

    # The recorded run: hoopjax's closed loop; what its controller read at each control instant
    # (the sensors' measurement) and the reference are the test inputs.
    import numpy as np

    loop_tolerance = LOOP_TOLERANCE_M[args.precision]
    trajectory = scenario.run(dtype=args.precision, seed=args.seed)
    t, ys, refs = control_instants(system, trajectory, scenario.dt, args.seed)
    commands, _ = program.replay(ys[0], ys, refs)
    status = int(trajectory.metrics.status)
    if status:
        warn(
            f"the recorded run failed at t = {float(trajectory.metrics.failure_time):g} s; its test vectors "
            "hold the frozen state after it"
        )

    check: dict = {"compiled": False}
    if not args.no_check:
        compiler = find_compiler()
        if compiler is None:
            warn("no C compiler found (cc, gcc, clang): the C was written but not compiled or checked here")
        else:
            with tempfile.TemporaryDirectory() as tmp:
                sources.write(tmp)
                try:
                    library_path = compile_library(
                        Path(tmp) / f"{program.interface.prefix}.c", Path(tmp) / "lib.so", compiler
                    )
                except RuntimeError as exc:
                    raise UsageError(f"the generated C does not compile: {exc}") from None
                library = CLibrary.for_program(program, library_path)
                replayed = library.replay(ys[0], ys, refs)
                vectors = relative_difference(replayed, commands)
                in_loop = dataclasses.replace(scenario, system=with_compiled_controller(system, library))
                around_c = in_loop.run(dtype=args.precision, seed=args.seed)
                gap = np.abs(np.asarray(around_c.states.o) - np.asarray(trajectory.states.o))
                position = float(np.max(gap))
                apart = np.flatnonzero(~(gap <= loop_tolerance))
                agrees_until = float(trajectory.t[apart[0]]) if apart.size else None
            check = {
                "compiled": True,
                "compiler": compiler_version(compiler),
                "flags": "-std=c99 -Wall -Wextra -pedantic -Werror -O2",
                "updates": len(t),
                "test_vectors_relative_difference": vectors,
                "in_loop_max_position_difference_m": position,
                "in_loop_agrees_until_s": agrees_until,
                "in_loop_tolerance_m": loop_tolerance,
            }
            if not vectors <= TOLERANCE[args.precision]:
                raise UsageError(
                    f"the compiled C differs from hoopjax by {vectors:.3g} of the largest command "
                    f"(tolerance {TOLERANCE[args.precision]:g}); nothing written"
                )
            if agrees_until is not None:
                # The controllers agree (above); a loop that does not settle amplifies their last-bit
                # differences (a 1e-16 m gap grows to 1 m within seconds in a saturating limit cycle).
                warn(
                    f"in the loop, the C's run and hoopjax's agree within {loop_tolerance:g} m until "
                    f"t = {agrees_until:g} s and then part (by up to {position:.2g} m): this closed loop "
                    "amplifies rounding differences (final error "
                    f"{float(trajectory.metrics.final_abs_error):.3g} m)"
                )

    described = scenario.describe()
    document = {
        "model": plant.NAME,
        "controller": args.controller,
        "precision": args.precision,
        "control_rate_hz": 1.0 / period,
        "period_s": period,
        "parameters": {p.path: p.value for p in sources.parameters},
        "delay_periods": timing.delay,
        "scenario": args.scenario,
        "recorded_run": {
            "T": described["T"],
            "dt": described["dt"],
            "beta_deg": described["beta_deg"],
            "plant": described["plant"],
            "status": status,
            "status_message": STATUS_NAMES[status],
        },
        "check": check,
        "made_by": made_by,
        "hoopjax_version": __version__,
        "units": {
            "parameters": "SI, as in the header's comments",
            "period_s, T, dt": "s",
            "control_rate_hz": "Hz",
            "test_vectors_relative_difference": "largest |C - hoopjax| command over the largest |command|",
            "in_loop_max_position_difference_m": "m: largest |o| difference of the loop run around the C",
            "in_loop_agrees_until_s": "s: when it first exceeds in_loop_tolerance_m (null: never)",
        },
    }
    prefix = program.interface.prefix
    with ResultFiles(out, "export") as files:
        for name, text in sources.files.items():
            files.write_bytes(name, text.encode())
        files.write_bytes("test_vectors.csv", test_vectors_csv(program, t, ys, refs, commands).encode())
        files.write_bytes("example_main.c", example_main(program, TOLERANCE[args.precision]).encode())
        files.write_bytes("export.json", (json.dumps(document, indent=2, allow_nan=False) + "\n").encode())
    if check["compiled"]:
        until = check["in_loop_agrees_until_s"]
        loop = (
            f"stays within {check['in_loop_max_position_difference_m']:.2g} m of hoopjax's"
            if until is None
            else f"agrees within {loop_tolerance:g} m with hoopjax's until t = {until:g} s"
        )
        print(
            f"checked: compiled with {check['compiler']} {check['flags']}; on the {check['updates']} test "
            f"vectors the C's commands are within {check['test_vectors_relative_difference']:.2g} of "
            f"hoopjax's (of the largest); in the loop its run {loop}"
        )
    rate = 1.0 / period
    print(
        f"wrote {prefix}.h, {prefix}.c ({args.precision}, {rate:g} Hz), test_vectors.csv, example_main.c and "
        f"export.json to {out}"
    )
    if system.sensors is not None:
        print(
            "note: the C reads y as hoopjax's sensors give it (quantized, noisy or estimated velocities, as "
            "the robot file says): the firmware must measure and estimate the same way (docs/export.md)"
        )
    print(
        f"replay on your machine: cd {out} && cc -std=c99 -O2 example_main.c {prefix}.c -lm -o replay "
        "&& ./replay test_vectors.csv"
    )
    return 0
