"""``hoopjax tune``: registered into the hoopjax command line as a plugin (entry point
``hoopjax.commands``), so that hoopjax never imports the tuning package."""

from __future__ import annotations

import json


def register(sub, helpers) -> None:
    """Add the ``tune`` subcommand to hoopjax's subparsers (defaults: :class:`TuneConfig`)."""
    from tuning.config import TuneConfig

    d = TuneConfig()
    p = sub.add_parser("tune", help="gradient-based gain tuning over the uncertain box (optax)")
    init = ",".join(f"{x:g}" for x in d.init)
    p.add_argument("--init", default=init, help=f"starting kp,kd,ki (default {init})")
    p.add_argument("--iters", type=int, default=d.iters, help=f"optimizer iterations (default {d.iters})")
    p.add_argument("--n-train", type=int, default=d.n_train, help="training rollouts (fixed batch)")
    p.add_argument("--n-val", type=int, default=d.n_val, help="held-out rollouts for the score")
    p.add_argument("--seed", type=int, default=d.seed)
    p.add_argument("--grad", choices=("forward", "reverse"), default=d.grad)
    p.add_argument(
        "--lr", type=float, default=d.learning_rate, help="Adam learning rate (unconstrained space)"
    )
    p.add_argument(
        "--resample-every", type=int, default=d.resample_every, help="redraw the batch every N iters"
    )
    p.add_argument("--T-train", type=float, default=d.T_train, help="training horizon in seconds")
    p.add_argument("--dt-train", type=float, default=d.dt_train, help="training RK4 step in seconds")
    p.add_argument(
        "--validate-every", type=int, default=d.validate_every, help="held-out score every N iters"
    )
    p.add_argument(
        "--patience",
        type=int,
        default=d.patience,
        help=f"stop after N iterations without a better training loss, 0 never (default {d.patience})",
    )
    p.add_argument("--resume", action="store_true", help="continue from DIR/checkpoint.npz")
    p.add_argument("--force", action="store_true", help="start afresh over an existing run in DIR")
    p.add_argument("--no-progress", action="store_true")
    helpers.add_device_options(p)
    helpers.add_hardware_options(p)
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(run=lambda args: cmd_tune(args, helpers))


def cmd_tune(args, helpers) -> int:
    helpers.configure_devices(args)
    from tuning.config import TuneConfig
    from tuning.optimize import held_out_score, tune
    from tuning.plots import plot_history

    init = helpers.parse_floats(args.init, 3, "--init kp,kd,ki")
    config = TuneConfig(
        init=tuple(init),
        iters=args.iters,
        n_train=args.n_train,
        n_val=args.n_val,
        seed=args.seed,
        grad=args.grad,
        learning_rate=args.lr,
        resample_every=args.resample_every,
        T_train=args.T_train,
        dt_train=args.dt_train,
        validate_every=args.validate_every,
        patience=args.patience,
    )
    out = helpers.output_dir(args.out)
    if args.resume and not (out / "checkpoint.npz").exists():
        raise helpers.UsageError(f"--resume: no checkpoint.npz in {args.out!r}")
    if args.resume and args.force:
        raise helpers.UsageError("--resume continues a run and --force replaces it: give one")
    existing = [name for name in ("checkpoint.npz", "gains.json") if (out / name).exists()]
    if existing and not (args.resume or args.force):
        raise helpers.UsageError(
            f"--out {args.out!r} holds a tuning run ({', '.join(existing)}): --resume it or --force a new one"
        )
    from hoopjax import __version__, robot

    args.dt = args.dt_train
    settings, hardware, _ = helpers.resolve_hardware(args, args.dt_train)
    nominal = helpers.nominal(settings)
    problem = {"nominal": nominal.as_dict(), "actuator_preset": nominal.actuator,
               "hardware": robot.describe(settings, hardware, args.dt_train)}  # fmt: skip
    version = {"hoopjax_version": __version__}
    result = tune(
        config,
        out_dir=out,
        resume=args.resume,
        progress=not args.no_progress,
        nominal=nominal,
        hardware=hardware,
        problem=problem,
    )
    from hoopjax.control import Gains

    paper = held_out_score(Gains(), config, nominal, hardware)
    report = dict(result.report)
    report["paper_gains"] = {"kp": 16.0, "kd": 7.0, "ki": 4.0, **paper}
    report.update(version)
    helpers.atomic_write(out / "gains.json", (json.dumps(report, indent=2) + "\n").encode())
    helpers.atomic_write(out / "history.json", (json.dumps(result.history, indent=1) + "\n").encode())
    plot_history(result.history, out, paper)
    brief = {k: report[k] for k in ("kp", "kd", "ki", "satisfied", "val_success_rate", "val_mean_capped_ise")}
    print(json.dumps({**brief, "paper_gains": report["paper_gains"]}, indent=2))
    print(f"wrote gains.json, history.json and plots to {out}")
    return 0
