"""``hoopjax sweep``: a Monte-Carlo robustness sweep over the parameter and incline box."""

from __future__ import annotations

import math

from hoopjax.cli._devices import add_device_options, configure_devices
from hoopjax.cli._errors import UsageError, warn
from hoopjax.cli._hardware import add_hardware_options, hardware_settings, resolve_hardware
from hoopjax.cli._outputs import output_dir
from hoopjax.cli._parse import count_value
from hoopjax.cli._problem import (
    add_actuator_option,
    add_box_from_options,
    add_controller_option,
    add_gains_option,
    add_model_option,
    add_progress_option,
    add_seed_option,
    add_step_option,
    add_x64_option,
    box_from,
    dtype_of,
    loop_gains,
    nominal_model,
    plant_package,
)


def register(sub, helpers) -> None:
    d = helpers.defaults
    p = sub.add_parser("sweep", help="Monte-Carlo robustness sweep over the parameter/incline box")
    add_model_option(p)
    add_gains_option(p)
    p.add_argument("--n", type=count_value, default=4096, help="number of rollouts (default 4096)")
    add_seed_option(p, "seed of the plant draws and sensor noise")
    p.add_argument(
        "--spread",
        type=float,
        default=d.SWEEP_SPREAD,
        help=f"{', '.join(d.BOX_FIELDS)} x U[1-s, 1+s] (default {d.SWEEP_SPREAD:g})",
    )
    p.add_argument("--beta-deg", type=float, default=d.SWEEP_BETA_DEG,
                   help=f"{d.SWEEP_INCLINE} (default {d.SWEEP_BETA_DEG:g})")  # fmt: skip
    add_box_from_options(p, d)
    add_actuator_option(p, d)
    add_controller_option(p, d)
    p.add_argument("--T", type=float, default=d.SWEEP_T, help=f"horizon in seconds (default {d.SWEEP_T:g})")
    add_step_option(p, d.SWEEP_DT)
    p.add_argument(
        "--chunk", type=count_value, default=None, help="rollouts per chunk (default 8192 per device)"
    )
    add_x64_option(p)
    add_progress_option(p)
    add_device_options(p)
    add_hardware_options(p, d)
    p.add_argument("--out", required=True, help="output directory (summary.json, results.npz)")
    p.set_defaults(run=run)


def run(args) -> int:
    import json

    configure_devices(args)
    import jax
    import numpy as np

    from hoopjax import __version__, robot
    from hoopjax._io import ResultFiles, rounded
    from hoopjax.core import NONFINITE_START_MESSAGE, nonfinite_from_the_start
    from hoopjax.sweeps import Criteria, sweep

    out = output_dir(args.out)
    ResultFiles.ensure_free(out, "sweep")
    window = Criteria().tail_window
    if math.isfinite(args.T) and 0 < args.T < 4 * window:
        warn(f"--T {args.T:g} s is short: success needs the tracking error within {Criteria().tolerance:g} m "
             f"over the final {window:g} s")  # fmt: skip
    settings = hardware_settings(args)
    plant = plant_package(settings)
    settings, hardware, dt = resolve_hardware(args, plant.defaults.SWEEP_DT, settings)
    dtype = dtype_of(args)
    nominal = nominal_model(settings)
    distribution = box_from(args, settings, nominal, args.beta_deg) or plant.distributions.box(
        args.spread, args.beta_deg, nominal=nominal
    )
    k = loop_gains(args)
    controller = plant.controllers.controller(
        args.controller, nominal, k if args.controller == "pid" else None
    )
    result = sweep(
        distribution,
        n=args.n,
        seed=args.seed,
        controller=controller,
        T=args.T,
        dt=dt,
        chunk=args.chunk,
        dtype=dtype,
        progress=not args.no_progress,
        hardware=hardware,
    )
    if np.all(nonfinite_from_the_start(result.metrics["status"], result.metrics["failure_time"], dt)):
        raise UsageError(NONFINITE_START_MESSAGE)
    if jax.process_index() != 0:
        return 0
    summary = dict(result.summary)
    summary.update(
        controller=args.controller,
        gains={"kp": k.kp, "kd": k.kd, "ki": k.ki} if args.controller == "pid" else None,
        spread=None if args.box_from else args.spread,
        box_from=None
        if not args.box_from
        else {"file": args.box_from, "standard_errors": args.box_k, "factors": dict(distribution.factors)},
        beta_deg=args.beta_deg,
        nominal=nominal.as_dict(),
        actuator_preset=settings.actuator or plant.defaults.ACTUATORS[0],
        hardware=robot.describe(settings, hardware, dt),
        hoopjax_version=__version__,
    )
    summary = rounded(summary)
    with ResultFiles(out, "sweep") as files:  # committed together: a kill leaves the old pair or the new one
        files.write_bytes("summary.json", (json.dumps(summary, indent=2) + "\n").encode())
        files.savez("results.npz", **result.metrics, **result.samples)
    n = summary["n"]
    se = lambda p: math.sqrt(max(p * (1 - p), 0.0) / n)  # noqa: E731  binomial standard error
    success, diverged, lost = summary["success_rate"], summary["diverged_rate"], summary["lost_track_rate"]
    print(f"{n} rollouts: success {success:.3f} ± {se(success):.3f}, "
          f"diverged {diverged:.3f} ± {se(diverged):.3f}, lost track {lost:.3f} ± {se(lost):.3f}, "
          f"mean capped ISE {summary['mean_capped_ise']:.4g} m^2 s, "
          f"median ISE {summary['median_ise']} m^2 s, p95 peak torque {summary['max_abs_tau_p95']} "
          f"N m ({summary['wall_time_s']:.3g} s)")  # fmt: skip
    print(f"success: {summary['success_definition']}")
    print(f"wrote {out / 'summary.json'} and {out / 'results.npz'}")
    return 0
