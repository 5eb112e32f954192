r"""Worst-case plant search: projected gradient ascent of the rollout cost over the uncertainty box.

Given gains, find the plants and inclines in the box on which they do worst. The
search runs in the unit cube ``z`` of :meth:`hoopjax.sweeps.Box.at` (one
coordinate per uncertain factor, then beta): from ``starts`` random points at
once (vmapped), each step takes the forward-mode gradient of the tuning cost
(:func:`tuning.objective.gains_cost`, the cost the tuner minimizes) and moves up
it with Adam, then projects back onto the cube (clip to [0, 1]). Adam's
per-coordinate normalization keeps the step size sane where the chaotic loop
makes the gradient's magnitude meaningless.

Budget: a forward-mode gradient in d coordinates costs about d + 1 rollouts, so
``starts x iters x (d + 1)`` rollout-equivalents; plain random sampling gets the
same number of rollouts for comparison.

Each reported plant is scored again with :func:`hoopjax.simulate`, the function
``hoopjax simulate`` calls, from the JSON's own values: its ISE is what that
command prints for the reported flags.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from hoopjax.control import Gains
from hoopjax.model import PARAM_FIELDS
from hoopjax.plants.hoop.scenarios import paper_scenario
from hoopjax.simulation import DEFAULT_OMEGA_A_LIMIT, STATUS_NAMES, Hardware
from tuning import best as best_iterate
from tuning.config import WORST_UNITS, TuneConfig
from tuning.objective import gains_cost
from tuning.problem import TuningProblem, as_problem

#: The plant parameters a worst case reports (g is never uncertain).
REPORTED = ("m_h", "I_h", "r", "m_a", "I_a", "l")


class FalsifyResult(NamedTuple):
    worst: list  #: one entry per start, worst first: plant, beta_deg, cost, ise, diverged, status
    random: dict  #: the worst of plain random sampling at the same budget
    history: np.ndarray  #: (iters + 1, starts) cost of each start's iterate
    random_history: np.ndarray  #: (rollouts,) running worst of the random samples, in draw order
    budget: int  #: rollout-equivalents spent by the search (and by random sampling)


def falsify(
    gains: Gains,
    config: TuneConfig | TuningProblem = TuneConfig(),
    nominal=None,
    hardware: Hardware | None = None,
    *,
    starts: int = 16,
    iters: int = 20,
    step: float = 0.1,
    seed: int = 0,
    progress: bool = False,
    compare_random: bool = True,
) -> FalsifyResult:
    """Search the box of ``config`` (``spread``, ``beta_deg``, ``scenario``, horizon ``T_train``,
    step ``dt_train``, the objective's weights; or a whole :class:`~tuning.problem.TuningProblem`)
    for the plants on which ``gains`` cost most.

    ``seed`` draws the starts and the random samples and is the sensor-noise seed of every
    rollout (``hoopjax simulate --seed``). ``compare_random=False`` skips the random sampling
    (``random`` is then None).
    """
    problem = as_problem(config, nominal, hardware)
    config = problem.config
    config.validate()
    for name, value in (("starts", starts), ("iters", iters)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"step must be positive and finite, got {step!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise ValueError(f"seed must be an integer in [0, 2^63), got {seed!r}")
    objective, box = problem.objective, problem.distribution
    d = box.dimension
    gains = jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float32), gains)
    best_z, best_cost, history = search(
        gains, objective, box, starts=starts, iters=iters, step=step, seed=seed, progress=progress
    )
    budget = starts * iters * (d + 1)
    scorer = _Scorer(gains, problem, seed)
    worst = sorted((scorer(box, best_z[i], best_cost[i]) for i in range(starts)), key=lambda e: -e["cost"])
    if not compare_random:
        return FalsifyResult(
            worst=worst, random=None, history=history, random_history=np.zeros(0), budget=budget
        )

    # Plain random sampling, the same number of rollouts, in chunks of `starts` (the program
    # compiled for the search's evaluation; budget is a whole number of them).
    samples = jax.random.uniform(jax.random.fold_in(jax.random.key(seed), 2), (budget, d), jnp.float32)
    random_costs = point_costs(gains, objective, box, samples, seed, step, chunk=starts)
    i_worst = int(np.nanargmax(np.where(np.isfinite(random_costs), random_costs, -np.inf)))
    random_entry = scorer(box, samples[i_worst], random_costs[i_worst])
    random_entry["rollouts"] = budget
    return FalsifyResult(
        worst=worst,
        random=random_entry,
        history=history,
        random_history=np.maximum.accumulate(random_costs),
        budget=budget,
    )


def search(gains: Gains, objective, box, *, starts: int, iters: int, step: float, seed: int, progress=False):
    """The ascent itself: (best cube point of each start (starts, d), its cost (starts,), the
    cost of every start's iterate at each step (iters + 1, starts)). ``seed``: the starts'
    draw and the sensor-noise key of every rollout."""
    from tqdm.auto import tqdm

    noise_key = jax.random.key(seed)
    ascend, evaluate = _programs(objective, box, float(step))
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
        history.append(np.asarray(value))
        best = best_iterate.update(best, z_before, history[-1], it, maximize=True)
    final, _ = evaluate(gains, noise_key, z)
    history.append(np.asarray(final))
    best = best_iterate.update(best, z, history[-1], iters, maximize=True)
    return best.u, best.value, np.stack(history)


def point_costs(gains: Gains, objective, box, z, seed: int, step: float = 0.1, chunk: int | None = None):
    """The tuning cost of ``gains`` at cube points ``z`` (one rollout each, sensor noise from
    ``seed``), by the search's own compiled evaluation (``step``: the search's), as a numpy
    array. ``chunk``: evaluate ``chunk`` points at a time (the search's number of starts, so
    that its compiled program serves any number of points that is a multiple of it)."""
    _, evaluate = _programs(objective, box, float(step))
    key = jax.random.key(seed)
    size = int(jnp.shape(z)[0])
    chunk = chunk or size
    return np.concatenate(
        [np.asarray(evaluate(gains, key, z[i : i + chunk])[0]) for i in range(0, size, chunk)]
    )


@functools.lru_cache(maxsize=4)
def _programs(objective, box, step: float):
    """(ascend, evaluate), jitted once per problem: later searches reuse them."""
    optimizer = optax.adam(step)

    def cost(gains, key, z):
        value, diverged, _ = gains_cost(objective, gains, box.case(box.at(z)), key=key)
        return value, diverged

    def ascend(gains, key, z, opt_state):
        one = jax.jacfwd(lambda v: (cost(gains, key, v)[0], cost(gains, key, v)), has_aux=True)
        jac, (value, _) = jax.vmap(one)(z)
        # Up the cost: Adam on its negative; a non-finite gradient moves nothing.
        jac = jnp.where(jnp.isfinite(jac), jac, 0.0)
        updates, opt_state = optimizer.update(-jac, opt_state, z)
        return jnp.clip(optax.apply_updates(z, updates), 0.0, 1.0), opt_state, value

    evaluate = jax.vmap(cost, in_axes=(None, None, 0))
    return jax.jit(ascend), jax.jit(evaluate)


class _Scorer:
    """A cube point as a JSON entry: its cost from the search, its ISE and status from
    :func:`hoopjax.simulate` of the entry's own (printed) values."""

    def __init__(self, gains, problem: TuningProblem, seed):
        self.gains = Gains(*(float(getattr(gains, k)) for k in ("kp", "kd", "ki")))
        self.problem, self.seed = problem, seed

    def __call__(self, box, z, cost) -> dict:
        sample = box.at(jnp.asarray(z))
        plant = {name: float(getattr(sample.plant, name)) for name in REPORTED}
        beta_deg = math.degrees(float(sample.beta))
        entry = {"plant": plant, "beta_deg": beta_deg}
        p = self.problem
        scenario = worst_scenario(entry, self.gains, p.config, p.nominal, p.hardware)
        m = scenario.run(seed=self.seed, omega_a_limit=DEFAULT_OMEGA_A_LIMIT).metrics
        return {
            "plant": plant,
            "beta_deg": beta_deg,
            "cost": float(cost),
            "ise": float(m.ise),
            "diverged": bool(int(m.status) != 0),
            "status": int(m.status),
            "status_message": STATUS_NAMES[int(m.status)],
            "failure_time": float(m.failure_time) if math.isfinite(float(m.failure_time)) else None,
            "z": [float(v) for v in np.asarray(z)],
            "z_names": [*(name for name, _ in box.factors), "beta"],
            "units": WORST_UNITS,
        }


def worst_scenario(entry: dict, gains: Gains, config: TuneConfig, nominal, hardware: Hardware):
    """The closed loop of a reported entry: exactly what ``hoopjax simulate --plant ... --plant-scale 1
    --beta-deg ...`` (:func:`simulate_command`) runs."""
    return paper_scenario(
        config.scenario, beta_deg=entry["beta_deg"], plant_overrides=entry["plant"], plant_scale=1.0,
        actuator=nominal.actuator, nominal_overrides={k: float(getattr(nominal, k)) for k in PARAM_FIELDS},
        gains=gains, T=config.T_train, dt=config.dt_train, hardware=hardware,
    )  # fmt: skip


def simulate_command(entry: dict, gains: Gains, config: TuneConfig, extra: tuple = ()) -> list[str]:
    """The ``hoopjax simulate`` arguments that rerun ``entry`` (its printed ISE is the entry's)."""
    plant = ",".join(f"{k}={entry['plant'][k]!r}" for k in REPORTED)
    return [
        "simulate", "--scenario", config.scenario, f"--plant={plant}", "--plant-scale", "1",
        f"--beta-deg={entry['beta_deg']!r}", f"--gains={gains.kp!r},{gains.kd!r},{gains.ki!r}",
        "--T", repr(config.T_train), "--dt", repr(config.dt_train), *extra,
    ]  # fmt: skip


__all__ = [
    "REPORTED",
    "FalsifyResult",
    "falsify",
    "point_costs",
    "search",
    "simulate_command",
    "worst_scenario",
]
