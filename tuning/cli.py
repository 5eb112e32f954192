"""``hoopjax tune``: registered into the hoopjax command line as a plugin (entry point
``hoopjax.commands``), so that hoopjax never imports the tuning package."""

from __future__ import annotations

import json


def register(sub, helpers) -> None:
    """Add the ``tune`` subcommand to hoopjax's subparsers (defaults: :class:`TuneConfig`)."""
    from tuning.config import SCENARIOS, TuneConfig

    d = TuneConfig()
    p = sub.add_parser("tune", help="gradient-based gain tuning over the uncertain box (optax)")
    init = ",".join(f"{x:g}" for x in d.init)
    p.add_argument("--init", default=init, help=f"starting kp,kd,ki (default {init})")
    p.add_argument("--iters", type=int, default=d.iters, help=f"optimizer iterations (default {d.iters})")
    p.add_argument("--n-train", type=int, default=d.n_train, help=f"training rollouts (default {d.n_train})")
    p.add_argument("--n-val", type=int, default=d.n_val, help=f"held-out rollouts (default {d.n_val})")
    p.add_argument("--seed", type=int, default=d.seed, help=f"seed of the batches (default {d.seed})")
    p.add_argument(
        "--grad", choices=("forward", "reverse"), default=d.grad, help=f"autodiff mode (default {d.grad})"
    )
    p.add_argument(
        "--lr",
        type=float,
        default=d.learning_rate,
        help=f"Adam learning rate, unconstrained space (default {d.learning_rate:g})",
    )
    p.add_argument(
        "--resample-every",
        type=int,
        default=d.resample_every,
        help="redraw the training batch every N iterations (default 0: never)",
    )
    p.add_argument(
        "--validate-every",
        type=int,
        default=d.validate_every,
        help=f"held-out score every N iterations (default {d.validate_every})",
    )
    p.add_argument(
        "--patience",
        type=int,
        default=d.patience,
        help=f"stop after N iterations without a better training loss, 0 never (default {d.patience})",
    )
    g = p.add_argument_group("the problem (default: the sweep's box and fixed point)")
    g.add_argument(
        "--spread",
        type=float,
        default=d.spread,
        help=f"m_h, I_h, m_a, I_a x U[1-s, 1+s] (default {d.spread:g})",
    )
    g.add_argument(
        "--beta-deg",
        type=float,
        default=d.beta_deg,
        help=f"incline beta ~ U[-B, B], degrees (default {d.beta_deg:g})",
    )
    g.add_argument(
        "--scenario", choices=SCENARIOS, default=d.scenario, help=f"reference (default {d.scenario})"
    )
    g.add_argument("--actuator", choices=("pendulum", "cart"), default=None, help="(default pendulum)")
    g.add_argument(
        "--T-train", type=float, default=d.T_train, help=f"training horizon, s (default {d.T_train:g})"
    )
    g.add_argument(
        "--dt-train", type=float, default=d.dt_train, help=f"training RK4 step, s (default {d.dt_train:g})"
    )
    g.add_argument("--T-val", type=float, default=d.T_val, help=f"held-out horizon, s (default {d.T_val:g})")
    w = p.add_argument_group("objective weights (per rollout: capped ISE in m^2 s plus these terms)")
    w.add_argument(
        "--effort-weight",
        type=float,
        default=d.effort_weight,
        help=f"per N^2 m^2 s of the control effort, integral of tau^2 (default {d.effort_weight:g})",
    )
    w.add_argument(
        "--torque-weight",
        type=float,
        default=d.torque_weight,
        help=f"per N m of the peak |tau| (default {d.torque_weight:g})",
    )
    w.add_argument(
        "--speed-weight",
        type=float,
        default=d.speed_weight,
        help=f"barrier on the actuator's peak speed (default {d.speed_weight:g})",
    )
    w.add_argument(
        "--tail-weight",
        type=float,
        default=d.tail_weight,
        help=f"final-window error relative to the success tolerance (default {d.tail_weight:g})",
    )
    w.add_argument(
        "--failure-weight",
        type=float,
        default=d.failure_weight,
        help=f"divergence penalty, m^2 s at t = 0, falling to 0 at T (default {d.failure_weight:g})",
    )
    p.add_argument("--resume", action="store_true", help="continue from DIR/checkpoint.npz")
    p.add_argument("--force", action="store_true", help="start afresh over an existing run in DIR")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    helpers.add_device_options(p)
    helpers.add_hardware_options(p)
    p.add_argument("--out", required=True, help="output directory (checkpoint, gains.json, history, plots)")
    p.set_defaults(run=lambda args: cmd_tune(args, helpers))


def cmd_tune(args, helpers) -> int:
    helpers.configure_devices(args)
    from tuning.config import TuneConfig
    from tuning.optimize import held_out, paired_difference, score, tune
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
        T_val=args.T_val,
        spread=args.spread,
        beta_deg=args.beta_deg,
        scenario=args.scenario,
        effort_weight=args.effort_weight,
        torque_weight=args.torque_weight,
        speed_weight=args.speed_weight,
        tail_weight=args.tail_weight,
        failure_weight=args.failure_weight,
    )
    config.validate()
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

    paper_run = held_out(Gains(), config, nominal, hardware)
    paper = score(paper_run)
    report = dict(result.report)
    report["paper_gains"] = {"kp": 16.0, "kd": 7.0, "ki": 4.0, **paper}
    # Tuned minus paper on the same held-out rollouts (paired standard errors).
    report["tuned_minus_paper"] = paired_difference(result.held_out, paper_run)
    report.update(version)
    from hoopjax.utils import ResultFiles

    with ResultFiles(out) as files:  # committed together: a kill leaves the old set or the new one
        files.write_bytes("gains.json", (json.dumps(report, indent=2) + "\n").encode())
        files.write_bytes("history.json", (json.dumps(result.history, indent=1) + "\n").encode())
        plot_history(result.history, files, paper)
    print(f"tune: {report['stop_reason']}")
    d = report["tuned_minus_paper"]
    for label, row in (("tuned", report), ("paper", report["paper_gains"])):
        print(
            f"{label}: kp {row['kp']:.4g}, kd {row['kd']:.4g}, ki {row['ki']:.4g}; held-out success "
            f"{row['val_success_rate']:.3f} ± {row['val_success_rate_se']:.3f}, "
            f"diverged {row['val_diverged_rate']:.3f}, mean capped ISE "
            f"{row['val_mean_capped_ise']:.4g} ± {row['val_mean_capped_ise_se']:.2g} m^2 s"
        )
    print(
        f"tuned - paper on the same {config.n_val} rollouts: success {d['success_rate']:+.3f} ± "
        f"{d['success_rate_se']:.3f}, mean capped ISE {d['mean_capped_ise']:+.4g} ± "
        f"{d['mean_capped_ise_se']:.2g} m^2 s"
    )
    print(f"wrote gains.json, history.json and tuning.png to {out}")
    return 0
