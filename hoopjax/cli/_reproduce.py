"""``hoopjax reproduce``: the paper's three scenarios, their figures, animations and summary."""

from __future__ import annotations

from hoopjax.cli._outputs import output_dir
from hoopjax.cli._problem import (
    add_progress_option,
    add_scenario_options,
    dtype_of,
    plant_package,
    scenario_kwargs,
)


def register(sub, helpers) -> None:
    p = sub.add_parser("reproduce", help="the plant's scenarios (the hoop's: the paper's three): figures and "
                       "summary.json")  # fmt: skip
    add_scenario_options(p, helpers.defaults)
    p.add_argument("--no-animation", action="store_true", help="skip the GIF of each scenario (10 s each)")
    add_progress_option(p)
    p.add_argument("--out", required=True, help="output directory (figures, GIFs, summary.json, config.json)")
    p.set_defaults(run=run)


def run(args) -> int:
    from hoopjax import __version__, robot
    from hoopjax._io import ResultFiles

    out = output_dir(args.out)
    ResultFiles.ensure_free(out, "reproduce")
    dtype = dtype_of(args)
    kwargs, settings = scenario_kwargs(args)
    plant = plant_package(settings)
    scenarios = {name: plant.scenarios.paper_scenario(name, **kwargs) for name in plant.scenarios.SCENARIOS}
    first = next(iter(scenarios.values()))
    config = {
        "command": "reproduce",
        "model": plant.NAME,
        "scenarios": {name: sc.describe() for name, sc in scenarios.items()},
        "hardware": robot.describe(settings, first.hardware, first.dt),
        "dtype": "float64" if args.x64 else "float32",
        "hoopjax_version": __version__,
    }
    summary = plant.reproduce.reproduce(args.out, scenarios=scenarios, dtype=dtype, config=config,
                        animate=not args.no_animation, progress=not args.no_progress)  # fmt: skip
    for name in scenarios:
        row = summary[name]
        settle = row["settling_time_2pct"]
        print(f"{name:16s} ISE {row['ise']:.4g} m^2 s, RMS error {row['rms_error']:.4g} m, settling time "
              + (f"{settle:.4g} s" if settle is not None else "never")
              + f", max |tau| {row['max_abs_tau']:.4g} N m, status: {row['status_message']}")  # fmt: skip
    print(f"wrote figures (PNG, PDF), {'animations, ' if not args.no_animation else ''}summary.json "
          f"and config.json to {args.out}")  # fmt: skip
    return 0
