r"""Falsification: search the uncertainty box for the plants on which a controller fails.

Given gains, find the plants and inclines in the box on which they do worst. The search runs in
the unit cube ``z`` of :meth:`~hoopjax.core.AbstractBox.at` (one coordinate per uncertain
factor, then beta) and climbs a *target*:

``margin`` (the default)
    the failure margin (:func:`hoopjax.sweeps.failure_margin`): positive exactly where the rollout
    fails (diverged or lost track), and below zero graded by how close it came (the peak actuator
    speed against its bound, the plant's excursion toward its failure mode, the final window's
    error). A failure is found when the margin is positive.
``cost``
    the tuning cost the tuner minimizes (:func:`tuning.objective.gains_cost`): capped and
    saturating, so flat wherever plants converge (min-max tuning climbs it).

Methods, each at the same budget of rollouts (a forward-mode gradient in d coordinates costs
``d + 1`` rollouts): ``gradient``, projected gradient ascent from ``starts`` random points at once
(vmapped forward-mode gradients, Adam, then a clip back onto the cube; Adam's per-coordinate
normalization keeps the step sane where the chaotic loop makes the gradient's magnitude
meaningless; ``window`` cuts the state's sensitivity every ``window`` seconds, the windowed
estimator of :mod:`tuning.gradients`), ``starts x iters x (d + 1)`` rollouts; ``cmaes``, CMA-ES
(the ``cma`` package) with ``starts`` points a generation inside the cube's bounds, for the same
number of rollouts; and plain random sampling, for comparison.

Each reported plant is scored again with :func:`hoopjax.simulate`, the function ``hoopjax
simulate`` calls, from the JSON's own values: its ISE, status and margin are what that command
gives for the reported flags.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from hoopjax import plants
from hoopjax.control import Gains
from hoopjax.plants import DEFAULT_PLANT
from hoopjax.simulation import DEFAULT_OMEGA_A_LIMIT, STATUS_NAMES, Hardware
from hoopjax.sweeps import failure_margin
from tuning import best as best_iterate
from tuning.config import (
    FALSIFY_ITERS,
    FALSIFY_METHODS,
    FALSIFY_STARTS,
    FALSIFY_STEP,
    FALSIFY_TARGET,
    TuneConfig,
    worst_units,
)
from tuning.objective import gains_cost
from tuning.problem import TuningProblem, as_problem

#: What a search climbs, and the searches there are.
TARGETS = ("margin", "cost")
METHODS = FALSIFY_METHODS
#: Falsification's defaults (the command line's too; :mod:`tuning.config`).
DEFAULT_TARGET, DEFAULT_METHODS = FALSIFY_TARGET, FALSIFY_METHODS
DEFAULT_STARTS, DEFAULT_ITERS, DEFAULT_STEP = FALSIFY_STARTS, FALSIFY_ITERS, FALSIFY_STEP
#: CMA-ES's initial step in the unit cube.
CMAES_SIGMA = 0.3
#: At most this many failing points of one method are scored and reported.
MAX_FAILURES_REPORTED = 8


class FalsifyResult(NamedTuple):
    worst: list  #: the searches' best points as entries, worst first (every method's)
    random: dict | None  #: the worst of plain random sampling at the same budget
    history: np.ndarray  #: (iters + 1, starts) the gradient search's target at each start's iterate
    random_history: np.ndarray  #: (rollouts,) running worst of the random samples, in draw order
    budget: int  #: rollouts spent by each method
    target: str = DEFAULT_TARGET  #: what the searches climbed
    #: per method ("gradient", "cmaes", "random"): rollouts, best value, failure found, and
    #: ``progress``, the running best against rollouts spent [(rollouts, best), ...]
    searches: dict | None = None
    failures: tuple = ()  #: every failing plant found (status not ok when rerun), worst first


def check_settings(problem: TuningProblem, *, target, methods, starts, iters, step, window, seed) -> tuple:
    """ValueError unless these falsification settings can run on ``problem`` (one check, for the
    function and the command line, before any work); returns the methods as a tuple."""
    config = problem.config
    config.validate(problem.model)
    if target not in TARGETS:
        raise ValueError(f"target must be one of {', '.join(TARGETS)}, got {target!r}")
    methods = tuple(methods)
    if not methods or any(m not in METHODS for m in methods) or len(set(methods)) != len(methods):
        raise ValueError(f"methods must be distinct names among {', '.join(METHODS)}, got {methods!r}")
    for name, value in (("starts", starts), ("iters", iters)):
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 100_000:
            raise ValueError(f"{name} must be an integer from 1 to 100000, got {value!r}")
    if "cmaes" in methods and starts < 2:
        raise ValueError(f"CMA-ES needs a population (starts) of at least 2, got {starts}")
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"step must be positive and finite, got {step!r}")
    if not (window == 0 or (math.isfinite(window) and config.dt_train <= window < config.T_train)):
        raise ValueError(
            f"window must be 0 (the exact gradient) or in [dt, T) = [{config.dt_train:g}, "
            f"{config.T_train:g}) s, got {window!r}"
        )
    if window and "gradient" not in methods:
        raise ValueError("window applies to the gradient search, which methods leaves out")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise ValueError(f"seed must be an integer in [0, 2^63), got {seed!r}")
    box = problem.distribution
    if not box.has_volume:
        raise ValueError("the box has no volume (every range is a single value): nothing to falsify")
    if box.varies_initial_state:
        raise ValueError(
            "falsify reports plants and inclines: a box with initial-state ranges is not supported"
        )
    return methods


def falsify(
    gains: Gains,
    config: TuneConfig | TuningProblem = TuneConfig(),
    nominal=None,
    hardware: Hardware | None = None,
    *,
    target: str = DEFAULT_TARGET,
    methods: tuple = DEFAULT_METHODS,
    starts: int = DEFAULT_STARTS,
    iters: int = DEFAULT_ITERS,
    step: float = DEFAULT_STEP,
    window: float = 0.0,
    seed: int = 0,
    progress: bool = False,
    compare_random: bool = True,
) -> FalsifyResult:
    """Search the box of ``config`` (``spread``, ``beta_deg``, ``scenario``, horizon ``T_train``,
    step ``dt_train``, the objective's weights; or a whole :class:`~tuning.problem.TuningProblem`)
    for the plants on which ``gains`` fail, or cost most (``target``), by ``methods``.

    Each method spends ``starts x (iters x (d + 1) + 1)`` rollouts (the gradient search's:
    ``iters`` forward-mode gradients of the ``starts`` iterates, then the last iterates' values).
    ``seed`` draws the starts and the random samples, seeds CMA-ES and is the sensor-noise seed
    of every rollout (``hoopjax simulate --seed``). ``compare_random=False`` skips the random
    sampling (``random`` is then None). ``window``: the gradient's sensitivity window, s (0: the
    exact gradient through the whole horizon).
    """
    problem = as_problem(config, nominal, hardware)
    methods = check_settings(problem, target=target, methods=methods, starts=starts, iters=iters, step=step,
                             window=window, seed=seed)  # fmt: skip
    objective, box = problem.objective, problem.distribution
    d = box.dimension
    gains = jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float32), gains)
    per_iteration = starts * (d + 1)
    budget = iters * per_iteration + starts
    scorer = Scorer(gains, problem, seed, target)
    worst, searches, failing = [], {}, []
    history = np.zeros((0, starts))
    if "gradient" in methods:
        ascent = dataclasses.replace(objective, gradient_window=window)
        best_z, best_value, history = search(
            gains, ascent, box, starts=starts, iters=iters, step=step, seed=seed, progress=progress,
            target=target,
        )  # fmt: skip
        entries = [scorer(box, best_z[i], best_value[i], "gradient") for i in range(starts)]
        worst += entries
        failing += entries
        running = np.maximum.accumulate(np.max(_ranked(history), axis=1))
        spent = [*((i + 1) * per_iteration for i in range(iters)), budget]
        searches["gradient"] = _summary(list(zip(spent, running, strict=True)), budget, entries, target)
    if "cmaes" in methods:
        points, values, curve = cmaes(gains, objective, box, popsize=starts, rollouts=budget, seed=seed,
                                      target=target)  # fmt: skip
        order = np.argsort(-_ranked(values), kind="stable")
        entries = [
            scorer(box, points[i], values[i], "cmaes") for i in [order[0], *_failing(values, order, target)]
        ]
        worst += entries[:1]
        failing += entries
        searches["cmaes"] = _summary(curve, budget, entries, target)
    worst.sort(key=lambda e: -_ranked(e["value"]))
    random_entry, random_history = None, np.zeros(0)
    if compare_random:
        # Plain random sampling, the same number of rollouts, in chunks of `starts` (the program
        # compiled for the search's evaluation; the budget is a whole number of them).
        samples = jax.random.uniform(jax.random.fold_in(jax.random.key(seed), 2), (budget, d), jnp.float32)
        values = point_costs(gains, objective, box, samples, seed, chunk=starts, target=target)
        order = np.argsort(-_ranked(values), kind="stable")
        entries = [
            scorer(box, samples[i], values[i], "random") for i in [order[0], *_failing(values, order, target)]
        ]
        random_entry = {**entries[0], "rollouts": budget}
        failing += entries
        random_history = np.maximum.accumulate(_ranked(values))
        # The running best at about 200 rollout counts, evenly spaced on a log scale.
        spent = np.unique(np.geomspace(1, budget, 200).astype(int))
        curve = [(int(n), float(random_history[n - 1])) for n in spent]
        searches["random"] = _summary(curve, budget, entries, target)
    return FalsifyResult(
        worst=worst, random=random_entry, history=history, random_history=random_history, budget=budget,
        target=target, searches=searches, failures=_distinct_failures(failing),
    )  # fmt: skip


def _ranked(values):
    """Values as a search ranks them: a NaN (an undefined cost) the worst, +inf (a non-finite
    run's margin) the highest."""
    return np.where(np.isnan(values), -np.inf, values)


def _failing(values, order, target: str) -> list:
    """The indices of the points after the best (``order[0]``) whose margin says they failed, best
    first, so that at most :data:`MAX_FAILURES_REPORTED` points in all are scored (the cost says
    nothing of failure: none)."""
    if target != "margin":
        return []
    return [int(i) for i in order[1:MAX_FAILURES_REPORTED] if values[i] > 0]


def _distinct_failures(entries: list) -> list:
    """The entries whose rerun failed, each plant and incline once, highest margin first."""
    seen, out = set(), []
    for e in sorted(entries, key=lambda e: -_ranked(e["margin"])):
        # The plant and its incline angles (an entry's only fields named *_deg).
        key = (tuple(e["plant"].values()), *(v for k, v in sorted(e.items()) if k.endswith("_deg")))
        if e["status"] != 0 and key not in seen:
            seen.add(key)
            out.append(e)
    return out


def _summary(curve, rollouts: int, entries: list, target: str) -> dict:
    """A method's record: its rollouts, the best value it reached, whether it found a failure
    (status not ok when rerun), how many distinct failing plants, and its progress
    [(rollouts spent, best so far), ...]."""
    failures = _distinct_failures(entries)
    return {
        "rollouts": rollouts,
        f"best_{target}": float(np.max(_ranked(np.array([e["value"] for e in entries])))),
        "failure_found": bool(failures),
        "failures": len(failures),
        "progress": [[int(n), float(v)] for n, v in curve],
    }


def cmaes(gains: Gains, objective, box, *, popsize: int, rollouts: int, seed: int, target: str):
    """CMA-ES up the target inside the unit cube: (every point evaluated (n, d), its value (n,),
    the running best after each generation [(rollouts, best), ...]). Generations of ``popsize``
    points, one rollout each, until ``rollouts`` are spent; the points are evaluated by the
    search's own compiled program."""
    import cma

    d = box.dimension
    es = cma.CMAEvolutionStrategy(
        np.full(d, 0.5), CMAES_SIGMA,
        {"bounds": [0.0, 1.0], "popsize": popsize, "seed": seed % (2**32 - 1) + 1, "verbose": -9,
         "maxfevals": rollouts},
    )  # fmt: skip
    points, values, curve, best = [], [], [], -np.inf
    while len(values) + popsize <= rollouts:
        xs = np.clip(np.asarray(es.ask()), 0.0, 1.0)
        v = _ranked(point_costs(gains, objective, box, jnp.asarray(xs, jnp.float32), seed, chunk=popsize,
                                target=target))  # fmt: skip
        # cma minimizes the negated value; +inf (a non-finite run's margin) is the best there is.
        es.tell(list(xs), list(np.clip(-v, -1e30, 1e30)))
        points.append(xs.astype(np.float32))  # the points as evaluated (cma's float64 digits vary by version)
        values += list(v)
        best = max(best, float(np.max(v)))
        curve.append((len(values), best))
    return np.concatenate(points), np.asarray(values), curve


def search(
    gains: Gains,
    objective,
    box,
    *,
    starts: int,
    iters: int,
    step: float,
    seed: int,
    target: str,
    progress=False,
):
    """The gradient ascent itself: (best cube point of each start (starts, d), its value of the
    target (starts,), the value of every start's iterate at each step (iters + 1, starts)).
    ``seed``: the starts' draw and the sensor-noise key of every rollout."""
    from tqdm.auto import tqdm

    noise_key = jax.random.key(seed)
    ascend = _ascent_program(objective, box, float(step), target)
    evaluate = _evaluation_program(objective, box, target)
    optimizer = optax.adam(step)
    z = jax.random.uniform(jax.random.fold_in(jax.random.key(seed), 1), (starts, box.dimension), jnp.float32)
    opt_state = optimizer.init(z)
    best = best_iterate.init(z, (starts,), maximize=True)
    history = []
    if progress:
        tqdm.write(f"falsify: compiling the search for {starts} starts x {objective.n_steps} steps (10-60 s)")
    for it in tqdm(range(iters), disable=not progress, desc="falsify", unit="iter", leave=False):
        z_before = z
        z, opt_state, value = ascend(gains, noise_key, z, opt_state)
        history.append(_ranked(np.asarray(value)))
        best = best_iterate.update(best, z_before, history[-1], it, maximize=True)
    history.append(_ranked(np.asarray(evaluate(gains, noise_key, z))))
    best = best_iterate.update(best, z, history[-1], iters, maximize=True)
    return best.u, best.value, np.stack(history)


def point_costs(gains: Gains, objective, box, z, seed: int, chunk: int | None = None, *, target: str):
    """The ``target`` (the tuning cost or the failure margin) of ``gains`` at cube points ``z`` (one
    rollout each, sensor noise from ``seed``), by the search's own compiled evaluation, as a numpy
    array. ``chunk``: evaluate ``chunk`` points at a time (the search's number of starts, so that
    its compiled program serves any number of points that is a multiple of it)."""
    evaluate = _evaluation_program(objective, box, target)
    key = jax.random.key(seed)
    size = int(jnp.shape(z)[0])
    chunk = chunk or size
    return np.concatenate([np.asarray(evaluate(gains, key, z[i : i + chunk])) for i in range(0, size, chunk)])


def _target(objective, box, target: str):
    """``value(gains, key, z)``: the target of one rollout at cube point ``z``."""
    horizon = objective.n_steps * objective.dt

    def value(gains, key, z):
        cost, _, metrics = gains_cost(objective, gains, box.case(box.at(z)), key=key)
        if target == "cost":
            return cost
        return failure_margin(metrics, objective.criteria, horizon, objective.dt)

    return value


@functools.lru_cache(maxsize=4)
def _ascent_program(objective, box, step: float, target: str):
    """One projected Adam step up the target from every start (jitted once per problem)."""
    optimizer = optax.adam(step)
    value = _target(objective, box, target)

    def ascend(gains, key, z, opt_state):
        one = jax.jacfwd(lambda v: (value(gains, key, v),) * 2, has_aux=True)
        jac, values = jax.vmap(one)(z)
        # Up the target: Adam on its negative; a non-finite gradient moves nothing.
        jac = jnp.where(jnp.isfinite(jac), jac, 0.0)
        updates, opt_state = optimizer.update(-jac, opt_state, z)
        return jnp.clip(optax.apply_updates(z, updates), 0.0, 1.0), opt_state, values

    return jax.jit(ascend)


@functools.lru_cache(maxsize=4)
def _evaluation_program(objective, box, target: str):
    """The target at a batch of cube points (jitted once per problem: later searches reuse it)."""
    return jax.jit(jax.vmap(_target(objective, box, target), in_axes=(None, None, 0)))


class Scorer:
    """A cube point as a JSON entry: the search's value of its target there, and its ISE, status
    and margin from :func:`hoopjax.simulate` of the entry's own (printed) values (with the
    rollout's sensor noise from ``seed``, as ``hoopjax simulate --seed`` draws it)."""

    def __init__(self, gains, problem: TuningProblem, seed, target: str):
        self.gains = Gains(*(float(getattr(gains, k)) for k in ("kp", "kd", "ki")))
        self.problem, self.seed, self.target = problem, seed, target

    def __call__(self, box, z, value, method: str) -> dict:
        entry = box.report(box.at(jnp.asarray(z)))
        p = self.problem
        scenario = worst_scenario(entry, self.gains, p.config, p.nominal, p.hardware, p.model)
        m = scenario.run(seed=self.seed, omega_a_limit=DEFAULT_OMEGA_A_LIMIT).metrics
        margin = float(failure_margin(m, p.objective.criteria, scenario.T, scenario.dt))
        return {
            **entry,
            "method": method,
            "target": self.target,
            "value": float(value),
            "margin": margin,
            "ise": float(m.ise),
            "diverged": bool(int(m.status) != 0),
            "status": int(m.status),
            "status_message": STATUS_NAMES[int(m.status)],
            "failure_time": float(m.failure_time) if math.isfinite(float(m.failure_time)) else None,
            "z": [float(v) for v in np.asarray(z)],
            "z_names": [name for name, _ in box.coordinates],
            "units": worst_units(p.model),
        }


def incline_of(entry: dict, model: str = DEFAULT_PLANT) -> dict:
    """The entry's incline angles, ``{"beta_deg": ..., ...}`` (plant ``model``'s)."""
    return {f"{name}_deg": entry[f"{name}_deg"] for name in plants.defaults(model).INCLINE_DEG}


def worst_scenario(
    entry: dict, gains: Gains, config: TuneConfig, nominal, hardware: Hardware, model: str = DEFAULT_PLANT
):
    """The closed loop of a reported entry: exactly what ``hoopjax simulate --plant ... --plant-scale 1
    --beta-deg ...`` (:func:`simulate_command`) runs."""
    return plants.load(model).scenarios.paper_scenario(
        config.scenario, **incline_of(entry, model), plant_overrides=entry["plant"], plant_scale=1.0,
        actuator=nominal.actuator, nominal_overrides={k: float(v) for k, v in nominal.as_dict().items()},
        gains=gains, T=config.T_train, dt=config.dt_train, hardware=hardware,
    )  # fmt: skip


def simulate_command(
    entry: dict, gains: Gains, config: TuneConfig, extra: tuple = (), model: str = DEFAULT_PLANT
) -> list[str]:
    """The ``hoopjax simulate`` arguments that rerun ``entry`` (its printed ISE is the entry's)."""
    plant = ",".join(f"{k}={v!r}" for k, v in entry["plant"].items())
    chosen = [] if model == DEFAULT_PLANT else ["--model", model]
    angles = [f"--{key.replace('_', '-')}={value!r}" for key, value in incline_of(entry, model).items()]
    return [
        "simulate", *chosen, "--scenario", config.scenario, f"--plant={plant}", "--plant-scale", "1",
        *angles, f"--gains={gains.kp!r},{gains.kd!r},{gains.ki!r}",
        "--T", repr(config.T_train), "--dt", repr(config.dt_train), *extra,
    ]  # fmt: skip


__all__ = [
    "DEFAULT_METHODS",
    "DEFAULT_TARGET",
    "METHODS",
    "TARGETS",
    "FalsifyResult",
    "Scorer",
    "check_settings",
    "cmaes",
    "falsify",
    "incline_of",
    "point_costs",
    "search",
    "simulate_command",
    "worst_scenario",
]
