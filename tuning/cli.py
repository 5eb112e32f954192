"""``hoopjax tune``: registered into the hoopjax command line as a plugin (entry point
``hoopjax.commands``), so that hoopjax never imports the tuning package."""

from __future__ import annotations

import dataclasses
import json


def register(sub, helpers) -> None:
    """Add the ``tune`` subcommand to hoopjax's subparsers (defaults: :class:`TuneConfig`)."""
    from tuning.config import GRADIENTS, TuneConfig

    d = TuneConfig.for_model(helpers.model)
    p = sub.add_parser("tune", help="gradient-based gain tuning over the uncertain box (optax)")
    init = ",".join(f"{x:g}" for x in d.init)
    helpers.add_model_option(p)
    helpers.add_controller_option(p)
    p.add_argument(
        "--gains", "--init", dest="init", default=None, metavar="KP,KD,KI",
        help=f"the PID's starting kp,kd,ki (default {init}; --init is the older name; the LQI starts "
        "from its default weights)",
    )  # fmt: skip
    count = helpers.count_value
    p.add_argument("--iters", type=count, default=d.iters, help=f"optimizer iterations (default {d.iters})")
    p.add_argument(
        "--n-train", type=count, default=d.n_train, help=f"training rollouts (default {d.n_train})"
    )
    p.add_argument("--n-val", type=count, default=d.n_val, help=f"held-out rollouts (default {d.n_val})")
    p.add_argument(
        "--seed", type=helpers.seed_value, default=d.seed, help=f"seed of the batches (default {d.seed})"
    )
    p.add_argument(
        "--grad",
        choices=("forward", "reverse"),
        default=d.grad,
        help=f"autodiff mode of the clipped and windowed gradients (default {d.grad})",
    )
    p.add_argument(
        "--gradient", choices=GRADIENTS, default=d.gradient,
        help="training-gradient estimator: exact per-rollout gradients clipped at 3x the batch median, "
        "the same with the sensitivity cut every --window s, or the Gaussian-smoothed cost's by "
        f"antithetic differences of scale --sigma (default {d.gradient})",
    )  # fmt: skip
    p.add_argument(
        "--window", type=float, default=None,
        help=f"windowed gradient: s between sensitivity cuts (default {d.window:g})",
    )  # fmt: skip
    p.add_argument(
        "--sigma", type=float, default=None,
        help=f"smoothed gradient: perturbation scale, unconstrained gains (default {d.sigma:g})",
    )  # fmt: skip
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
    _add_problem_options(p, d, helpers)
    p.add_argument(
        "--T-train", type=float, default=d.T_train, help=f"training horizon, s (default {d.T_train:g})"
    )
    p.add_argument(
        "--dt-train", type=float, default=d.dt_train, help=f"training RK4 step, s (default {d.dt_train:g})"
    )
    p.add_argument("--T-val", type=float, default=d.T_val, help=f"held-out horizon, s (default {d.T_val:g})")
    p.add_argument(
        "--front", type=int, default=None, metavar="K",
        help="tune K weightings at once, from tracking first to success first, and write the trade-off "
        "front (front.json, front.png; default: one run)",
    )  # fmt: skip
    p.add_argument(
        "--baselines", type=int, default=None, metavar="N",
        help="with --front: random search and CMA-ES, N loss evaluations each, on the same axes "
        "(default 128; 0: none)",
    )  # fmt: skip
    p.add_argument(
        "--adversarial", type=int, default=None, metavar="R",
        help="min-max tuning: R rounds of a worst-case plant search, each followed by tuning with the "
        "worst plants found added to the batch; compared with the plain tuner (default: plain tuning)",
    )  # fmt: skip
    p.add_argument(
        "--adversarial-starts", type=int, default=None, metavar="A",
        help="with --adversarial: searches per round, and worst plants kept in the batch (default 16)",
    )  # fmt: skip
    p.add_argument(
        "--adversarial-iters", type=int, default=None, metavar="I",
        help="with --adversarial: ascent steps of each search (default 10; the held-out search: 2I)",
    )  # fmt: skip
    p.add_argument(
        "--adversarial-tune-iters", type=int, default=None, metavar="N",
        help="with --adversarial: tuning iterations after each search (default --iters / R)",
    )  # fmt: skip
    p.add_argument("--resume", action="store_true", help="continue from DIR/checkpoint.npz")
    p.add_argument("--force", action="store_true", help="start afresh over an existing run in DIR")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    helpers.add_device_options(p)
    helpers.add_hardware_options(p)
    p.add_argument("--out", required=True, help="output directory (checkpoint, gains.json, history, plots)")
    p.set_defaults(run=lambda args: cmd_tune(args, helpers))

    from hoopjax.sweeps.defaults import CE_FINAL, CE_LEVELS, CE_SAMPLES, MC_ROLLOUTS
    from tuning.config import FALSIFY_ITERS as DEFAULT_ITERS
    from tuning.config import FALSIFY_METHODS as DEFAULT_METHODS
    from tuning.config import FALSIFY_STARTS as DEFAULT_STARTS
    from tuning.config import FALSIFY_STEP as DEFAULT_STEP
    from tuning.config import FALSIFY_TARGET as DEFAULT_TARGET

    p = sub.add_parser(
        "falsify", help="search the uncertainty box for plants that make the controller fail; P(fail)"
    )
    helpers.add_model_option(p)
    p.add_argument(
        "--gains", default=helpers.GAINS_TEXT, help=f"kp,kd,ki to falsify (default {helpers.GAINS_TEXT})"
    )
    p.add_argument(
        "--target", choices=("margin", "cost"), default=DEFAULT_TARGET,
        help="what the searches climb: the failure margin (positive: failed) or the tuning cost "
        f"(default {DEFAULT_TARGET})",
    )  # fmt: skip
    p.add_argument(
        "--method", default=",".join(DEFAULT_METHODS), metavar="M[,M]",
        help=f"searches, each at the same budget: gradient, cmaes (default {','.join(DEFAULT_METHODS)}); "
        "random sampling at that budget is always run beside them",
    )  # fmt: skip
    p.add_argument(
        "--starts", type=int, default=DEFAULT_STARTS,
        help=f"gradient ascents run at once from random points, and CMA-ES's population "
        f"(default {DEFAULT_STARTS})",
    )  # fmt: skip
    p.add_argument(
        "--iters", type=int, default=DEFAULT_ITERS,
        help=f"ascent steps of each gradient search; the budget of every method is starts x iters x "
        f"(coordinates + 1) rollouts (default {DEFAULT_ITERS})",
    )  # fmt: skip
    p.add_argument("--step", type=float, default=DEFAULT_STEP,
                   help=f"Adam step in the unit box (default {DEFAULT_STEP:g})")  # fmt: skip
    p.add_argument(
        "--window", type=float, default=0.0, metavar="S",
        help="cut the gradient's state sensitivity every S seconds (the windowed estimator; default 0: "
        "the exact gradient)",
    )  # fmt: skip
    helpers.add_seed_option(p, "seed of the starts, samples and sensor noise")
    _add_problem_options(p, d, helpers)
    p.add_argument("--T", type=float, default=d.T_train, help=f"horizon, s (default {d.T_train:g})")
    p.add_argument("--dt", type=float, default=d.dt_train, help=f"RK4 step, s (default {d.dt_train:g})")
    g = p.add_argument_group("failure probability (--probability)")
    g.add_argument(
        "--probability", action="store_true",
        help="also estimate P(fail) over the box: Monte Carlo with an exact interval, and cross-entropy "
        "importance sampling",
    )  # fmt: skip
    g.add_argument(
        "--mc-rollouts", type=int, default=None, metavar="N",
        help=f"Monte-Carlo rollouts, 0 for none (default {MC_ROLLOUTS})",
    )  # fmt: skip
    g.add_argument(
        "--ce-samples", type=int, default=None, metavar="N",
        help=f"cross-entropy points per level, 0 for none (default {CE_SAMPLES})",
    )  # fmt: skip
    g.add_argument("--ce-final", type=int, default=None, metavar="N",
                   help=f"points of the cross-entropy estimate (default {CE_FINAL})")  # fmt: skip
    g.add_argument("--ce-levels", type=int, default=None, metavar="L",
                   help=f"most cross-entropy levels (default {CE_LEVELS})")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    helpers.add_hardware_options(p)
    p.add_argument(
        "--out", required=True, help="output directory (worst.json, falsify.json, worst.png; probability.png)"
    )
    p.set_defaults(run=lambda args: cmd_falsify(args, helpers))


def _add_problem_options(p, d, helpers) -> None:
    """The problem (box, reference, actuator) and the objective's weights, for tune and falsify
    (the plant's own: its scenarios, box and incline)."""
    plant = helpers.defaults
    g = p.add_argument_group("the problem (default: the sweep's box and the first scenario)")
    g.add_argument(
        "--spread",
        type=float,
        default=d.spread,
        help=f"{', '.join(plant.BOX_FIELDS)} x U[1-s, 1+s] (default {d.spread:g})",
    )
    g.add_argument(
        "--beta-deg",
        type=float,
        default=d.beta_deg,
        help=f"incline {plant.SWEEP_INCLINE} (default B = {d.beta_deg:g})",
    )
    helpers.add_box_from_options(g)
    g.add_argument(
        "--scenario", choices=plant.SCENARIOS, default=d.scenario,
        help=f"reference, and where the rollouts start (default {d.scenario})",
    )  # fmt: skip
    helpers.add_actuator_option(g)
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


#: Flags that apply to one mode only: (flag, dest, the mode's dest, the mode's value or None for
#: "given", the default).
MODE_FLAGS = (
    ("--window", "window", "gradient", "windowed", None),
    ("--sigma", "sigma", "gradient", "smoothed", None),
    ("--baselines", "baselines", "front", None, 128),
    ("--adversarial-starts", "adversarial_starts", "adversarial", None, 16),
    ("--adversarial-iters", "adversarial_iters", "adversarial", None, 10),
    ("--adversarial-tune-iters", "adversarial_tune_iters", "adversarial", None, None),
)


def _resolve_mode_flags(args, helpers) -> None:
    """Refuse a flag given without its mode (it would be ignored); fill in the defaults."""
    from tuning.config import TuneConfig

    for flag, dest, mode, value, default in MODE_FLAGS:
        mode_value = getattr(args, mode)
        active = mode_value is not None if value is None else mode_value == value
        given = getattr(args, dest)
        if given is not None and not active:
            needs = f"--{mode.replace('_', '-')} {value}" if value else f"--{mode.replace('_', '-')}"
            raise helpers.UsageError(f"{flag} applies to {needs} only")
        if given is None:
            setattr(args, dest, getattr(TuneConfig, dest) if hasattr(TuneConfig, dest) else default)


def _config(args, helpers, **fields):
    """A :class:`TuneConfig` of the problem and weight flags, plus ``fields`` (the plant's
    defaults for the rest), checked for the plant."""
    from tuning.config import TuneConfig

    weights = ("effort_weight", "torque_weight", "speed_weight", "tail_weight", "failure_weight")
    names = ("spread", "beta_deg", "scenario", *weights)
    config = TuneConfig.for_model(helpers.model, **{name: getattr(args, name) for name in names}, **fields)
    config.validate(helpers.model)
    return config


def build_problem(args, helpers, dt_default: float, make_config):
    """(the run's :class:`~tuning.problem.TuningProblem`, the merged robot settings, the plant step):
    built once here, at the command's entry, and handed to every engine the command runs.
    ``make_config(dt)``: the run's settings for the resolved step."""
    from hoopjax import robot
    from tuning.problem import TuningProblem

    settings, hardware, dt = helpers.resolve_hardware(args, dt_default)
    nominal = helpers.nominal(settings)
    config = make_config(dt)
    box = helpers.box_from(args, settings, nominal, config.beta_deg)
    description = {"nominal": nominal.as_dict(), "actuator_preset": nominal.actuator,
                   "hardware": robot.describe(settings, hardware, dt)}  # fmt: skip
    if box is not None:
        description["box_from"] = {"file": args.box_from, "standard_errors": args.box_k}
    return TuningProblem(config, nominal, hardware, description, box, model=helpers.model), settings, dt


def cmd_tune(args, helpers) -> int:
    helpers.configure_devices(args)
    from tuning.config import TuneConfig
    from tuning.optimize import paired_difference, score, tune
    from tuning.plots import plot_history

    _resolve_mode_flags(args, helpers)
    if args.controller != "pid":
        if args.init is not None:
            raise helpers.UsageError(f"--gains sets the PID's starting gains; the {args.controller.upper()} "
                                     "is tuned from its default weights")  # fmt: skip
        for flag, value in (("--front", args.front), ("--adversarial", args.adversarial)):
            if value is not None:
                raise helpers.UsageError(f"{flag} tunes the PID's gains; drop it or use --controller pid")
    start = TuneConfig.for_model(helpers.model).init
    init = helpers.parse_floats(args.init or ",".join(f"{x:g}" for x in start), 3, "--gains kp,kd,ki")
    config = _config(
        args,
        helpers,
        controller=args.controller,
        init=tuple(init),
        iters=args.iters,
        n_train=args.n_train,
        n_val=args.n_val,
        seed=args.seed,
        grad=args.grad,
        gradient=args.gradient,
        window=args.window,
        sigma=args.sigma,
        learning_rate=args.lr,
        resample_every=args.resample_every,
        T_train=args.T_train,
        dt_train=args.dt_train,
        validate_every=args.validate_every,
        patience=args.patience,
        T_val=args.T_val,
    )
    from hoopjax.utils import ResultFiles

    out = helpers.output_dir(args.out)
    if args.front is not None and args.adversarial is not None:
        raise helpers.UsageError("--front and --adversarial are different runs: give one")
    kind = "front" if args.front is not None else "adversarial" if args.adversarial is not None else "tune"
    ResultFiles.ensure_free(out, kind)
    if args.front is not None:
        return _cmd_front(args, helpers, config, out)
    if args.adversarial is not None:
        return _cmd_adversarial(args, helpers, config, out)
    if args.resume and not (out / "checkpoint.npz").exists():
        raise helpers.UsageError(f"--resume: no checkpoint.npz in {args.out!r}")
    if args.resume and args.force:
        raise helpers.UsageError("--resume continues a run and --force replaces it: give one")
    existing = [name for name in ("checkpoint.npz", "gains.json") if (out / name).exists()]
    if existing and not (args.resume or args.force):
        raise helpers.UsageError(
            f"--out {args.out!r} holds a tuning run ({', '.join(existing)}): --resume it or --force a new one"
        )
    from hoopjax import __version__

    args.dt = args.dt_train
    problem, _, _ = build_problem(args, helpers, args.dt_train, lambda dt: config)
    version = {"hoopjax_version": __version__}
    result = tune(problem, out_dir=out, resume=args.resume, progress=not args.no_progress)
    import jax

    parametrization = problem.parametrization
    baseline, label = parametrization.baseline()
    paper_run = problem.held_out(baseline)
    if jax.process_index() != 0:  # process 0 writes the result
        return 0
    paper = score(paper_run)
    report = {"model": problem.model, **result.report}  # `export --from` checks it
    conditions = parametrization.conditions(baseline)
    row = (
        "paper_gains"
        if label == "paper"
        else f"{label}_{'gains' if config.controller == 'pid' else 'weights'}"
    )
    report[row] = {**parametrization.describe(baseline), **({"satisfied": conditions["satisfied"]}
                   if conditions else {}), **paper}  # fmt: skip
    # Tuned minus the baseline on the same held-out rollouts (paired standard errors).
    report[f"tuned_minus_{label}"] = paired_difference(result.held_out, paper_run)
    report["next_step"] = next_step(report[f"tuned_minus_{label}"], conditions.get("satisfied", True), label)
    report.update(version)
    exact = (*parametrization.describe(baseline), *parametrization.units)  # what runs (gains, K): exactly
    report = rounded_report(report, exact=exact)
    from hoopjax.utils import ResultFiles

    with ResultFiles(out, "tune") as files:  # committed together: a kill leaves the old set or the new one
        files.write_bytes("gains.json", (json.dumps(report, indent=2) + "\n").encode())
        files.write_bytes("history.json", (json.dumps(result.history, indent=1) + "\n").encode())
        plot_history(result.history, files, paper, names=tuple(parametrization.describe(baseline)),
                     baseline=label)  # fmt: skip
    print(f"tune: {report['stop_reason']}")
    d = report[f"tuned_minus_{label}"]
    for name, values in (("tuned", report), (label, report[row])):
        described = ", ".join(f"{k} {values[k]:.4g}" for k in parametrization.describe(baseline))
        print(
            f"{name}: {described}; held-out success "
            f"{values['val_success_rate']:.3f} ± {values['val_success_rate_se']:.3f}, "
            f"diverged {values['val_diverged_rate']:.3f}, mean capped ISE "
            f"{values['val_mean_capped_ise']:.4g} ± {values['val_mean_capped_ise_se']:.2g} m^2 s"
        )
    print(
        f"tuned - {label} on the same {config.n_val} rollouts: success {d['success_rate']:+.3f} ± "
        f"{d['success_rate_se']:.3f}, mean capped ISE {d['mean_capped_ise']:+.4g} ± "
        f"{d['mean_capped_ise_se']:.2g} m^2 s"
    )
    if report["next_step"]:
        print(f"next step: {report['next_step']}")
    print(f"wrote gains.json, history.json and tuning.png to {out}")
    return 0


def rounded_report(report: dict, exact=("kp", "kd", "ki")) -> dict:
    """gains.json as written: every figure to 6 significant digits, with a units block; the
    tuned parameters ``exact`` kept exactly (they are what the next command will run)."""
    from hoopjax._io import rounded
    from tuning.config import GAIN_UNITS, REPORT_UNITS
    from tuning.parametrization import LQIWeights

    def walk(value):
        if isinstance(value, dict):
            return {k: v if k in exact else walk(v) for k, v in value.items()}
        if isinstance(value, list):
            return [walk(v) for v in value]
        return rounded(value)

    units = REPORT_UNITS
    if report.get("controller", "pid") != "pid":
        units = {
            **{k: v for k, v in REPORT_UNITS.items() if k not in GAIN_UNITS and "kp" not in k},
            **LQIWeights.units,
        }
    return {**walk(report), "units": units}


def next_step(difference: dict, paper_satisfied: bool, baseline: str = "paper") -> str | None:
    """What to do when the tuned gains score worse than the paper's on the held-out rollouts
    (beyond two standard errors on success or on capped ISE); None when they do not."""
    worse_success = difference["success_rate"] < -2 * (difference["success_rate_se"] or 0.0)
    worse_ise = difference["mean_capped_ise"] > 2 * (difference["mean_capped_ise_se"] or 0.0)
    if not (worse_success or worse_ise):
        return None
    if baseline != "paper":
        return (f"the tuned controller scores worse than the {baseline} design on the held-out rollouts: "
                "keep that design, or tune longer (--iters, --n-train) (docs/tuning.md)")  # fmt: skip
    advice = (
        "the tuned gains score worse than the paper's on the held-out rollouts: keep the paper's gains"
        if paper_satisfied
        else "the tuned gains score worse than the paper's on the held-out rollouts (which fail the "
        "paper's conditions on this robot)"
    )
    return f"{advice}, or tune longer (--iters, --n-train) or with --gradient windowed (docs/tuning.md)"


def cmd_falsify(args, helpers) -> int:
    from hoopjax.utils import ResultFiles

    out = helpers.output_dir(args.out)
    ResultFiles.ensure_free(out, "falsify")
    gains = helpers.parse_gains(args.gains)
    for name in ("kp", "kd", "ki"):
        if getattr(gains, name) <= 0:
            raise helpers.UsageError(f"--gains: {name} must be positive, got {getattr(gains, name):g}")
    problem, _, _ = build_problem(
        args, helpers, args.dt, lambda dt: _config(args, helpers, T_train=args.T, dt_train=dt)
    )
    config, hardware = problem.config, problem.hardware
    box = problem.distribution
    from tuning.falsify import check_settings

    methods = check_settings(problem, target=args.target, methods=[m.strip() for m in args.method.split(",")],
                             starts=args.starts, iters=args.iters, step=args.step, window=args.window,
                             seed=args.seed)  # fmt: skip
    probability = _probability_settings(args, helpers, box)

    from hoopjax import __version__
    from hoopjax.utils import ResultFiles, finite_or_none
    from tuning.config import worst_units
    from tuning.falsify import falsify, simulate_command
    from tuning.plots import plot_falsification, plot_probability

    result = falsify(gains, problem, target=args.target, methods=methods, starts=args.starts,
                     iters=args.iters, step=args.step, window=args.window, seed=args.seed,
                     progress=not args.no_progress)  # fmt: skip
    # Every flag that shapes the system, so the printed simulate command reruns the same one.
    extra = ["--seed", str(args.seed)] + (["--smooth-limit"] if args.smooth_limit else [])
    for dest in ("actuator", "robot", "motor", "torque_limit", "control_rate", "delay", "noise",
                 "encoder_counts", "velocity", "velocity_filter", "friction"):  # fmt: skip
        if getattr(args, dest) is not None:
            extra += [f"--{dest.replace('_', '-')}={getattr(args, dest)!s}"]

    def with_command(entry):
        command = simulate_command(entry, gains, config, tuple(extra), problem.model)
        entry["simulate"] = "hoopjax " + " ".join(command)
        return entry

    for entry in [*result.worst, *result.failures, *([result.random] if result.random else [])]:
        with_command(entry)
    estimates = None
    if probability is not None:
        from hoopjax.sweeps import failure_probability
        from tuning.falsify import Scorer

        estimates = failure_probability(
            box, seed=args.seed, progress=not args.no_progress, **probability,
            controller=problem.parametrization.controller(gains, box.nominal),
            reference=problem.reference(), T=config.T_train, dt=config.dt_train,
            hardware=hardware,
        )  # fmt: skip
        design, ce = estimates["design_point"], estimates["estimates"][-1]
        estimates["design_entry"] = (
            None if design is None
            else with_command(Scorer(gains, problem, args.seed, "margin")(
                box, design, ce.details["design_margin"], "cross_entropy"))
        )  # fmt: skip
    report = {
        "model": problem.model,
        "gains": {"kp": gains.kp, "kd": gains.kd, "ki": gains.ki},
        "target": result.target,
        "failure_found": bool(result.failures),
        "budget_rollouts": result.budget,
        "starts": args.starts,
        "iters": args.iters,
        "methods": result.searches,
        "worst": result.worst[0],
        "failures": result.failures,
        "random_sampling": result.random,
        "problem": {**problem.description,
                    "spread": config.spread, "beta_deg": config.beta_deg, "scenario": config.scenario,
                    "T": config.T_train, "dt": config.dt_train, "seed": args.seed},
        "units": {**worst_units(problem.model),
                  "worst.json": "the entries of worst.json carry these units and z_names",
                  "failure_found": "a search found a plant whose rerun fails (the probability's own failures "
                  "are counted in failure_probability)",
                  "failure_probability": "fraction of the box's rollouts that fail (diverge or lose track); "
                  "ci95: the 95 % interval"},
        "hoopjax_version": __version__,
    }  # fmt: skip
    if estimates is not None:
        report["failure_probability"] = [e.as_dict() for e in estimates["estimates"]]
        report["design_point"] = estimates["design_entry"]
        report["cross_entropy_levels"] = [
            {
                "threshold": lv.threshold,
                "failures": lv.failures,
                "components": [
                    {"weight": float(w), "z_of_mean": [float(v) for v in z]}
                    for w, z in zip(lv.proposal.weights, lv.proposal.cube_means(), strict=True)
                ],
            }
            for lv in estimates["levels"]
        ]
    with ResultFiles(out, "falsify") as files:
        for name, value in (("worst.json", result.worst), ("falsify.json", report)):
            files.write_bytes(
                name, (json.dumps(finite_or_none(value), indent=2, allow_nan=False) + "\n").encode()
            )
        plot_falsification(result, files, problem, gains, args.seed)
        if estimates is not None:
            plot_probability(estimates, files, problem, gains)
    _print_falsification(result, estimates)
    written = "worst.json, falsify.json, worst.png" + (" and probability.png" if estimates else "")
    print(f"wrote {written} to {out}")
    return 0


def _probability_settings(args, helpers, box) -> dict | None:
    """The failure-probability settings of the command line (None without --probability), checked
    before any work."""
    from hoopjax.sweeps import check_cross_entropy
    from hoopjax.sweeps.defaults import CE_ELITE, CE_FINAL, CE_LEVELS, CE_SAMPLES, MC_ROLLOUTS

    given = [
        f for f in ("mc_rollouts", "ce_samples", "ce_final", "ce_levels") if getattr(args, f) is not None
    ]
    if not args.probability:
        if given:
            raise helpers.UsageError(
                f"--{given[0].replace('_', '-')} sets the failure probability: add --probability"
            )
        return None
    mc = MC_ROLLOUTS if args.mc_rollouts is None else args.mc_rollouts
    samples = CE_SAMPLES if args.ce_samples is None else args.ce_samples
    final = CE_FINAL if args.ce_final is None else args.ce_final
    levels = CE_LEVELS if args.ce_levels is None else args.ce_levels
    if mc < 0 or samples < 0:
        raise helpers.UsageError("--mc-rollouts and --ce-samples must be 0 (skip) or positive")
    if mc == 0 and samples == 0:
        raise helpers.UsageError("--probability needs a method: --mc-rollouts or --ce-samples above 0")
    if mc > 2**31 - 1:
        raise helpers.UsageError(f"--mc-rollouts must be below 2^31, got {mc}")
    if samples:
        try:
            check_cross_entropy(box.dimension, samples=samples, final=final, elite=CE_ELITE, levels=levels)
        except ValueError as exc:
            raise helpers.UsageError(f"--probability: {exc}") from None
    return {"monte_carlo_rollouts": mc or None, "cross_entropy_samples": samples or None,
            "cross_entropy_final": final, "levels": levels}  # fmt: skip


def _print_falsification(result, estimates) -> None:
    name = {"gradient": "gradient ascent", "cmaes": "CMA-ES", "random": "random sampling"}
    print(f"falsify: {result.target} target, {result.budget} rollouts per method")
    for method, record in result.searches.items():
        found = f"failure found ({record['failures']} plant(s))" if record["failure_found"] else "no failure"
        print(f"  {name[method]}: {found}, best {result.target} {record['best_' + result.target]:.4g}")
    if result.failures:
        w = result.failures[0]
        when = f"{w['status_message']} at t = {w['failure_time']:.4g} s"
        print(f"a failing plant ({when}), rerun: {w['simulate']}")
    else:
        w = result.worst[0]
        closest = f"the closest (margin {w['margin']:.4g})"
        print(f"no failure found by the searches; {closest}, rerun: {w['simulate']}")
    if estimates is None:
        return
    for e in estimates["estimates"]:
        label = "Monte Carlo" if e.method == "monte_carlo" else "cross entropy"
        ci = "no interval" if e.ci95 is None else f"95 % [{e.ci95[0]:.3g}, {e.ci95[1]:.3g}]"
        note = f"; {e.details['note']}" if "note" in e.details else ""
        final = e.details.get("final_samples")
        among = (
            f"of {e.rollouts}" if final is None else f"among its final {final} ({e.rollouts} rollouts in all)"
        )
        value = "no estimate" if e.estimate is None else f"{e.estimate:.3g}"
        print(f"P(fail), {label}: {value}, {ci}; {e.failures} failed {among}{note}")


def _cmd_front(args, helpers, config, out) -> int:
    if not 1 <= args.front <= 64:
        raise helpers.UsageError(f"--front must be between 1 and 64 weightings, got {args.front}")
    if args.resume:
        raise helpers.UsageError("--front runs are not resumable: drop --resume")
    if not 0 <= args.baselines <= 100_000:
        raise helpers.UsageError(f"--baselines must be between 0 and 100000, got {args.baselines}")
    if (out / "front.json").exists() and not args.force:
        raise helpers.UsageError(f"--out {args.out!r} holds a front (front.json): --force a new one")
    import time

    from hoopjax import __version__
    from hoopjax.control import Gains
    from hoopjax.utils import ResultFiles
    from tuning.front import derivative_free_points, dominates, tune_front
    from tuning.optimize import gains_dict, score
    from tuning.plots import plot_front

    args.dt = args.dt_train
    problem, _, _ = build_problem(args, helpers, args.dt_train, lambda dt: config)
    start = time.perf_counter()
    result = tune_front(problem, args.front, progress=not args.no_progress)
    paper = {**gains_dict(Gains()), **score(problem.held_out(Gains()))}
    wall = time.perf_counter() - start
    baselines = {}
    if args.baselines:
        baselines = derivative_free_points(problem, args.baselines, seed=config.seed)
    import jax

    if jax.process_index() != 0:  # process 0 writes the result
        return 0
    for point in result.points:
        point["dominates_paper_gains"] = dominates(point, paper)
    report = {
        "model": problem.model,
        "points": result.points,
        "paper_gains": paper,
        "derivative_free": baselines,
        "wall_time_s": wall,
        "iterations": int(result.history.shape[0]),
        "config": dataclasses.asdict(config),
        "problem": problem.description,
        "hoopjax_version": __version__,
    }
    with ResultFiles(out, "front") as files:
        files.write_bytes("front.json", (json.dumps(result.points, indent=2) + "\n").encode())
        files.write_bytes("front_report.json", (json.dumps(report, indent=2) + "\n").encode())
        plot_front(result.points, paper, files, baselines)
    for p in result.points:
        mark = "  (as good as the paper's gains on both)" if p["dominates_paper_gains"] else ""
        gains = f"kp {p['kp']:7.3f} kd {p['kd']:6.3f} ki {p['ki']:6.3f}"
        print(f"x{p['weights']['factor']:<6.3g} {gains}: success {p['val_success_rate']:.3f}, "
              f"mean capped ISE {p['val_mean_capped_ise']:.4g} m^2 s{mark}")  # fmt: skip
    iterations = result.history.shape[0]
    print(f"paper gains: success {paper['val_success_rate']:.3f}, mean capped ISE "
          f"{paper['val_mean_capped_ise']:.4g} m^2 s; {iterations} iterations in {wall:.0f} s")  # fmt: skip
    for name, p in baselines.items():
        print(f"{name.replace('_', ' ')} ({p['evaluations']} loss evaluations): kp {p['kp']:.3f} "
              f"kd {p['kd']:.3f} ki {p['ki']:.3f}: success {p['val_success_rate']:.3f}, mean capped ISE "
              f"{p['val_mean_capped_ise']:.4g} m^2 s")  # fmt: skip
    print(f"wrote front.json, front_report.json and front.png to {out}")
    return 0


def _cmd_adversarial(args, helpers, config, out) -> int:
    for flag, value, top in (("--adversarial", args.adversarial, 1000),
                             ("--adversarial-starts", args.adversarial_starts, 4096),
                             ("--adversarial-iters", args.adversarial_iters, 10_000)):  # fmt: skip
        if not 1 <= value <= top:
            raise helpers.UsageError(f"{flag} must be between 1 and {top}, got {value}")
    if args.adversarial_tune_iters is not None and not 1 <= args.adversarial_tune_iters <= args.iters:
        raise helpers.UsageError(f"--adversarial-tune-iters must be between 1 and --iters ({args.iters}), "
                                 f"got {args.adversarial_tune_iters}")  # fmt: skip
    if args.adversarial_starts >= args.n_train:
        raise helpers.UsageError(
            f"--adversarial-starts ({args.adversarial_starts}) must be below --n-train ({args.n_train}): "
            "the worst plants replace that many"
        )
    if args.resume:
        raise helpers.UsageError("--adversarial runs are not resumable: drop --resume")
    if (out / "gains.json").exists() and not args.force:
        raise helpers.UsageError(f"--out {args.out!r} holds a tuning result (gains.json): --force a new one")
    import time

    from hoopjax import __version__
    from hoopjax.control import Gains
    from hoopjax.utils import ResultFiles
    from tuning.adversarial import tune_adversarial
    from tuning.falsify import falsify, incline_of
    from tuning.optimize import gains_dict, paired_difference, score, tune
    from tuning.plots import plot_adversarial
    from tuning.problem import VALIDATION_SEED_OFFSET

    args.dt = args.dt_train
    problem, _, _ = build_problem(args, helpers, args.dt_train, lambda dt: config)
    if not problem.distribution.has_volume:
        raise helpers.UsageError(
            "--adversarial searches the box for its worst plants: this box has no volume"
        )
    progress = not args.no_progress
    start = time.perf_counter()
    result = tune_adversarial(problem, rounds=args.adversarial, starts=args.adversarial_starts,
                              search_iters=args.adversarial_iters,
                              iters_per_round=args.adversarial_tune_iters, progress=progress)  # fmt: skip
    wall_adversarial = time.perf_counter() - start
    plain = tune(problem, progress=progress)
    wall_plain = time.perf_counter() - start - wall_adversarial
    runs, held = {}, {}
    for name, gains in (
        ("adversarial", result.gains),
        ("plain_tuner", plain.gains),
        ("paper_gains", Gains()),
    ):
        runs[name] = problem.held_out(gains)
        # The held-out worst case: a fresh search (other starts, other noise), twice as long.
        worst = falsify(gains, problem, target="cost", methods=("gradient",), starts=args.adversarial_starts,
                        iters=2 * args.adversarial_iters, seed=config.seed + VALIDATION_SEED_OFFSET,
                        compare_random=False).worst[0]  # fmt: skip
        case = {"plant": worst["plant"], **incline_of(worst, problem.model)}
        held[name] = {**gains_dict(gains), **score(runs[name]), "worst_case_cost": worst["value"],
                      "worst_case_ise": worst["ise"], "worst_case_diverged": worst["diverged"],
                      "worst_case": case}  # fmt: skip
    import jax

    if jax.process_index() != 0:  # process 0 writes the result
        return 0
    report = {
        "model": problem.model,
        **held["adversarial"],
        "chosen_round": result.chosen_round,
        "rounds": result.rounds,
        "held_out": held,
        "adversarial_minus_plain": paired_difference(runs["adversarial"], runs["plain_tuner"]),
        "adversarial_minus_paper": paired_difference(runs["adversarial"], runs["paper_gains"]),
        "wall_time_s": {"adversarial": wall_adversarial, "plain_tuner": wall_plain},
        "search": {"rounds": args.adversarial, "starts": args.adversarial_starts,
                   "tune_iters_per_round": len(result.history) // args.adversarial,
                   "iters": args.adversarial_iters, "held_out_iters": 2 * args.adversarial_iters},
        "config": dataclasses.asdict(config),
        "problem": problem.description,
        "hoopjax_version": __version__,
    }  # fmt: skip
    report = rounded_report(report)
    with ResultFiles(out, "adversarial") as files:
        files.write_bytes("gains.json", (json.dumps(report, indent=2) + "\n").encode())
        files.write_bytes("history.json", (json.dumps(result.history, indent=1) + "\n").encode())
        plot_adversarial(result.rounds, held, files)
    print(f"tune --adversarial: {args.adversarial} rounds in {wall_adversarial:.0f} s (plain tuner "
          f"{wall_plain:.0f} s); reported: round {result.chosen_round}")  # fmt: skip
    for name, row in held.items():
        print(f"{name.replace('_', ' ')}: kp {row['kp']:.4g}, kd {row['kd']:.4g}, ki {row['ki']:.4g}; "
              f"held-out success {row['val_success_rate']:.3f}, mean capped ISE "
              f"{row['val_mean_capped_ise']:.4g} m^2 s; "
              f"worst case found: cost {row['worst_case_cost']:.4g}, ISE {row['worst_case_ise']:.4g} m^2 s"
              f"{', diverged' if row['worst_case_diverged'] else ''}")  # fmt: skip
    print(f"wrote gains.json, history.json and adversarial.png to {out}")
    return 0
