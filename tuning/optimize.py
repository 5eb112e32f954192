"""Gradient-based gain tuning with optax, resumable from atomic checkpoints.

Iterates in the unconstrained space of :class:`tuning.feasible.FeasibleGains`,
so every iterate satisfies the paper's conditions. Training uses a fixed batch
(common random numbers), optionally redrawn every ``resample_every``
iterations; the held-out score is the sweep's metrics on a separate batch.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import pathlib
import sys
import time
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from hoopjax.control import Gains
from hoopjax.simulation import Hardware
from hoopjax.utils import atomic_savez
from tuning import best as best_iterate
from tuning.config import TuneConfig
from tuning.gradients import GradientEstimator, estimator_for
from tuning.objective import Objective, replicate
from tuning.problem import TuningProblem, as_problem

CHECKPOINT = "checkpoint.npz"
GRADIENT_SEED_OFFSET = 2_000_003  #: a smoothed gradient's perturbations, apart from every batch
#: The estimator settings of a checkpoint written before they existed (resumable with these).
PRE_ESTIMATOR_SETTINGS = {"gradient": "clipped", "window": 5.0, "sigma": 0.2, "controller": "pid"}


class TuneResult(NamedTuple):
    gains: Gains  #: the tuned parameters: the PID's Gains, or the LQI's weights
    history: list
    report: dict
    held_out: object = None  #: the reported gains' held-out sweep (a SweepResult)


def training_batch(config: TuneConfig, draw: int = 0, nominal=None):
    """The ``draw``-th fixed training batch of a run (:meth:`TuningProblem.training_batch`)."""
    return TuningProblem(config, nominal).training_batch(draw)


def make_objective(config: TuneConfig, nominal=None, hardware: Hardware | None = None) -> Objective:
    """The training objective a run with ``config`` minimizes (:attr:`TuningProblem.objective`).

    ``hardware``: the robot's actuator, sensors, friction and timing (default: the ideal loop).
    """
    return TuningProblem(config, nominal, hardware or Hardware()).objective


def make_optimizer(config: TuneConfig) -> optax.GradientTransformation:
    schedule = optax.cosine_decay_schedule(config.learning_rate, config.iters, alpha=0.1)
    return optax.chain(optax.clip_by_global_norm(config.clip_norm), optax.adam(schedule))


def train_step(objective: Objective, config: TuneConfig):
    """The jitted optimizer step ``step(u, opt_state, batch, noise) -> (u, opt_state, gradient)``,
    shared by every run (and resume) with the same objective, estimator and optimizer settings
    (the others, seed or patience, do not change the program). ``noise``: :func:`gradient_noise`."""
    optimizer_settings = {k: getattr(config, k) for k in ("learning_rate", "iters", "clip_norm")}
    return _compiled_train_step(objective, estimator_for(config), tuple(optimizer_settings.items()))


@functools.lru_cache(maxsize=8)
def _compiled_train_step(objective: Objective, estimator: GradientEstimator, optimizer_settings: tuple):
    config = TuneConfig(**dict(optimizer_settings))
    optimizer = make_optimizer(config)

    @jax.jit
    def step(u, opt_state, batch, noise):
        g = estimator(objective, u, batch, noise_key(noise))
        updates, opt_state = optimizer.update(g.grad, opt_state, u)
        return optax.apply_updates(u, updates), opt_state, g

    return step


def gradient_noise(config: TuneConfig, iteration: int):
    """The (seed, iteration) pair a stochastic estimator draws its perturbations from, placed
    as the step's outputs are (a traced argument: every iteration runs the same program)."""
    return replicate(jnp.asarray([(config.seed + GRADIENT_SEED_OFFSET) % 2**32, iteration], jnp.uint32))


def noise_key(noise):
    """The PRNG key of :func:`gradient_noise` (inside the jitted step)."""
    return jax.random.fold_in(jax.random.key(noise[0]), noise[1])


def held_out(gains: Gains, config: TuneConfig, nominal=None, hardware: Hardware | None = None):
    """The held-out sweep of ``gains`` (:meth:`TuningProblem.held_out`)."""
    return TuningProblem(config, nominal, hardware or Hardware()).held_out(gains)


def score(result) -> dict:
    """The held-out figures of a sweep, with standard errors: binomial for the rates, of the mean
    for the capped ISE. ``val_rms_error``: sqrt(mean ISE / T) over the rollouts that did not diverge."""
    s, m = result.summary, result.metrics
    n = s["n"]
    binomial = lambda p: float(np.sqrt(p * (1 - p) / n))  # noqa: E731
    capped = np.asarray(m["capped_ise"], float)
    alive = ~(np.asarray(m["diverged"]) | np.asarray(m["lost_track"]))
    ise = np.asarray(m["ise"], float)[alive]
    return {
        "val_success_rate": s["success_rate"],
        "val_success_rate_se": binomial(s["success_rate"]),
        "val_diverged_rate": s["diverged_rate"],
        "val_diverged_rate_se": binomial(s["diverged_rate"]),
        "val_mean_capped_ise": s["mean_capped_ise"],
        "val_mean_capped_ise_se": float(capped.std(ddof=1) / np.sqrt(n)) if n > 1 else None,
        "val_max_abs_tau_p95": s["max_abs_tau_p95"],
        "val_rms_error": float(np.sqrt(ise.mean() / s["T"])) if ise.size else None,
    }


def paired_difference(tuned, paper) -> dict:
    """Tuned minus paper on the same held-out rollouts, with the standard errors of the paired
    means (the rollouts are common, so the difference is far tighter than either score)."""
    n = tuned.summary["n"]
    out = {}
    for name, key in (
        ("success_rate", "success"),
        ("diverged_rate", "diverged"),
        ("mean_capped_ise", "capped_ise"),
    ):
        d = np.asarray(tuned.metrics[key], float) - np.asarray(paper.metrics[key], float)
        out[name] = float(d.mean())
        out[f"{name}_se"] = float(d.std(ddof=1) / np.sqrt(n)) if n > 1 else None
    return out


def held_out_score(gains: Gains, config: TuneConfig, nominal=None, hardware: Hardware | None = None) -> dict:
    """:func:`score` of :func:`held_out`."""
    return score(held_out(gains, config, nominal, hardware))


def gains_dict(g: Gains) -> dict:
    """``{"kp", "kd", "ki"}`` as floats (the form of every report)."""
    return {"kp": float(g.kp), "kd": float(g.kd), "ki": float(g.ki)}


def describe_gradient(config: TuneConfig) -> str:
    """The estimator in words, for progress lines."""
    if config.gradient == "smoothed":
        return f"smoothed gradient, sigma {config.sigma:g}"
    window = f", cut every {config.window:g} s" if config.gradient == "windowed" else ""
    return f"{config.grad}-mode gradient{window}, clipped at {config.clip_factor:g}x the median"


def _save_checkpoint(path: pathlib.Path, config, u, opt_state, iteration, history, best, problem) -> None:
    leaves = jax.tree_util.tree_leaves(opt_state)
    arrays = {f"opt_{i}": np.asarray(leaf) for i, leaf in enumerate(leaves)}
    atomic_savez(  # a crash leaves the previous checkpoint intact
        path,
        u=np.asarray(u),
        best_u=np.asarray(best.u),
        best_loss=np.asarray(best.value),
        iteration=np.asarray(iteration),
        config=np.asarray(json.dumps(dataclasses.asdict(config))),
        problem=np.asarray(json.dumps(problem)),
        history=np.asarray(json.dumps(history)),
        **arrays,
    )


def _load_checkpoint(path: pathlib.Path, config: TuneConfig, u_template, template_state, problem):
    """The saved run, checked in full before any work: a damaged file or one made for another
    run is a one-line ``ValueError`` naming the file."""
    from hoopjax.utils import read_npz

    def corrupt(reason):
        return ValueError(f"checkpoint {path} is corrupt ({reason}); start afresh with --force")

    try:
        data = read_npz(path)
    except ValueError as err:
        raise corrupt(err) from None
    treedef = jax.tree_util.tree_structure(template_state)
    opt_names = [f"opt_{i}" for i in range(treedef.num_leaves)]
    required = ["u", "best_u", "best_loss", "iteration", "config", "problem", "history", *opt_names]
    missing = [name for name in required if name not in data]
    if missing:
        raise corrupt(f"missing {', '.join(missing[:4])}{' ...' if len(missing) > 4 else ''}")
    try:
        saved_config, saved_problem, history = (
            json.loads(str(data[k])) for k in ("config", "problem", "history")
        )
    except ValueError:
        raise corrupt("its configuration or history is not JSON") from None
    if not isinstance(saved_config, dict) or not isinstance(history, list):
        raise corrupt("its configuration or history has the wrong form")
    # Checkpoints from before the choice of estimator were made with the clipped gradient.
    for name, value in PRE_ESTIMATOR_SETTINGS.items():
        saved_config.setdefault(name, value)
    if saved_problem != json.loads(json.dumps(problem)):
        raise ValueError(
            f"checkpoint {path} was made for another configuration (the robot or the problem differs)"
        )
    mine = json.loads(json.dumps(dataclasses.asdict(config)))
    changed = sorted(k for k in mine if saved_config.get(k) != mine[k] and k not in EXTENSIBLE)
    if changed:
        raise ValueError(
            f"checkpoint {path} was made for another configuration ({', '.join(changed)} differ)"
        )
    opt_leaves = jax.tree_util.tree_leaves(template_state)
    expected = {"u": np.shape(u_template), "best_u": np.shape(u_template), "best_loss": (), "iteration": ()}
    expected.update({name: np.shape(leaf) for name, leaf in zip(opt_names, opt_leaves, strict=True)})
    for name, shape in expected.items():
        array = data[name]
        if array.shape != shape or array.dtype.kind not in "fiu":
            raise corrupt(f"{name} has shape {array.shape} and type {array.dtype}, not {shape} numbers")
        if name != "best_loss" and not np.all(np.isfinite(data[name])):
            raise corrupt(f"{name} is not finite")
    iteration = int(data["iteration"])
    if iteration < 0 or len(history) != iteration:
        raise corrupt(f"iteration {iteration} does not match its history of {len(history)} rows")
    if iteration > config.iters:
        raise ValueError(
            f"checkpoint {path} has {iteration} iterations done: give --iters above it to extend the run "
            f"(got {config.iters})"
        )
    leaves = [
        jnp.asarray(data[name], dtype=np.asarray(leaf).dtype)
        for name, leaf in zip(opt_names, opt_leaves, strict=True)
    ]
    return (
        jnp.asarray(data["u"], dtype=np.asarray(u_template).dtype),
        jax.tree_util.tree_unflatten(treedef, leaves),
        iteration,
        history,
        best_iterate.BestIterate(
            u=jnp.asarray(data["best_u"], dtype=np.asarray(u_template).dtype),
            value=np.asarray(float(data["best_loss"])),
            iteration=np.asarray(_best_iteration(history)),
        ),
    )


#: Settings a resumed run may change: more iterations extend a finished run (the cosine
#: schedule then spans the new count from the iteration reached), and the patience.
EXTENSIBLE = ("iters", "patience")


def tune(
    config: TuneConfig | TuningProblem = TuneConfig(),
    *,
    out_dir=None,
    resume: bool = False,
    progress: bool = True,
    stop_after: int | None = None,
    nominal=None,
    hardware: Hardware | None = None,
    description: dict | None = None,
) -> TuneResult:
    """Run (or resume) a tuning run; writes checkpoints into ``out_dir`` if given.

    ``config``: the run's settings, or a whole :class:`~tuning.problem.TuningProblem` (then
    without the three below). ``stop_after`` ends the run after that many iterations of this
    call (as an interruption would), leaving a checkpoint to resume from. ``hardware``: tune for
    a robot's actuator, sensors, friction and timing; ``description``: a JSON-ready description
    of the problem, stored in the checkpoint (resume refuses another) and the report.
    """
    from tqdm.auto import tqdm

    problem = as_problem(config, nominal, hardware, description)
    config = problem.config  # checked when the problem was made
    objective = problem.objective
    parametrization = problem.parametrization
    optimizer = make_optimizer(config)
    u = parametrization.start(config)
    opt_state = optimizer.init(u)
    start, history = 0, []
    best = best_iterate.init(u)  # the iterate with the lowest training loss so far
    checkpoint = pathlib.Path(out_dir) / CHECKPOINT if out_dir is not None else None
    if resume:
        if checkpoint is None or not checkpoint.exists():
            raise ValueError(f"nothing to resume: no {CHECKPOINT} in {out_dir}")
        u, opt_state, start, history, best = _load_checkpoint(
            checkpoint, config, u, opt_state, problem.description
        )
    if checkpoint is not None:
        checkpoint.parent.mkdir(parents=True, exist_ok=True)

    step = train_step(objective, config)
    u, opt_state = replicate((u, opt_state))  # placed as the step's outputs are: one compile

    batch, batch_draw = None, None
    t0 = time.perf_counter() - (history[-1]["wall_time_s"] if history else 0.0)
    end = config.iters if stop_after is None else min(config.iters, start + stop_after)
    if progress and start < end:
        tqdm.write(f"tune: compiling the training step for {config.n_train} rollouts x {objective.n_steps} "
                   f"steps ({describe_gradient(config)}; 10-60 s)", file=sys.stderr)  # fmt: skip
    with tqdm(
        total=config.iters, initial=start, disable=not progress, desc="tune", unit="iter", leave=False
    ) as bar:
        for it in range(start, end):
            if best_iterate.exhausted(best, it - 1, config.patience):
                # The loss has not improved for `patience` iterations: past the cliff
                # the survivors' gradient keeps climbing (docs/tuning.md); stop here.
                if checkpoint is not None:
                    _save_checkpoint(checkpoint, config, u, opt_state, it, history, best, problem.description)
                break
            draw = it // config.resample_every if config.resample_every else 0
            if draw != batch_draw:
                batch, batch_draw = problem.training_batch(draw), draw
            gains = parametrization(u)
            u_before = u
            u, opt_state, g = step(u, opt_state, batch, gradient_noise(config, it))
            best = best_iterate.update(best, u_before, float(g.loss), it)
            row = {
                "iter": it,
                "loss": float(g.loss),
                **parametrization.describe(gains),
                "grad_norm": float(jnp.linalg.norm(g.grad)),
                "median_rollout_grad_norm": float(g.median_norm),
                "masked_rollouts": int(g.masked),
                "clipped_rollouts": int(g.clipped),
                "wall_time_s": time.perf_counter() - t0,
            }
            if (it + 1) % config.validate_every == 0 or it + 1 == config.iters:
                row.update(score(problem.held_out(parametrization(u))))
                row["val_gains"] = parametrization.describe(parametrization(u))
            history.append(row)
            bar.set_postfix(loss=f"{row['loss']:.3f}")
            bar.update(1)
            if checkpoint is not None and ((it + 1) % config.checkpoint_every == 0 or it + 1 == end):
                _save_checkpoint(checkpoint, config, u, opt_state, it + 1, history, best, problem.description)
    # The training loss is not monotone: where more rollouts cross into divergence the
    # survivors' gradient cannot see it coming. Report the best iterate, not the last.
    final = parametrization(best.u)
    scored = problem.held_out(final)
    report = _report(final, parametrization, config, history, score(scored), problem.description)
    return TuneResult(gains=final, history=history, report=report, held_out=scored)


def _best_iteration(history) -> int:
    """Index of the lowest training loss so far (-1 before the first iteration, or when no loss
    was a number): the first strict minimum, the iterate :func:`tuning.best.update` keeps."""
    best = best_iterate.init(jnp.zeros(()))
    for i, row in enumerate(history):
        best = best_iterate.update(best, jnp.zeros(()), row["loss"], i)
    return int(best.iteration)


def _report(gains, parametrization, config: TuneConfig, history, scores: dict, problem) -> dict:
    best_iter = _best_iteration(history) if history else None
    done = len(history)
    if config.patience and history and done - best_iter > config.patience:
        stop = f"stopped early at iteration {done} (patience {config.patience}); best iteration {best_iter}"
    elif done < config.iters:
        stop = f"interrupted at iteration {done} of {config.iters}; best iteration {best_iter}"
    else:
        stop = f"ran all {config.iters} iterations; best iteration {best_iter}"
    return {
        "controller": parametrization.controller_name,
        **parametrization.describe(gains),
        **parametrization.conditions(gains),
        **parametrization.extra(gains),
        **scores,
        "iterations_done": len(history),
        "stop_reason": stop,
        "stopped_early": len(history) < config.iters,
        "devices": jax.device_count(),  # the training batch is split over all of them
        "best_iteration": best_iter,
        "best_training_loss": history[best_iter]["loss"] if history and best_iter >= 0 else None,
        "config": dataclasses.asdict(config),
        "problem": problem,
    }
