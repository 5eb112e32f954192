r"""The success / tracking trade-off front in one run: K weightings of the objective at once.

Point i of the front minimizes the tuning loss with the success-side weights
(``tail_weight`` and ``failure_weight``) multiplied by ``f_i``, the factors
log-spaced from ``low`` (tracking first: the capped ISE dominates) to ``high``
(success first: settling in the band and not diverging dominate). The K
iterates, their optax states and their weights are stacked along a leading
axis and one jitted, vmapped step updates all of them: one compiled program,
its training batch sharded over the devices like the sweeps. Each point keeps
the iterate with its lowest training loss; a point whose loss has not improved
for ``patience`` iterations is frozen, and the run ends when all are. The
reported gains are then scored on the held-out batch.
"""

from __future__ import annotations

import functools
import sys
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from hoopjax.simulation import Hardware
from tuning import best as best_iterate
from tuning.config import TuneConfig
from tuning.gradients import estimator_for
from tuning.objective import Weights, loss, replicate
from tuning.optimize import gains_dict, gradient_noise, make_optimizer, noise_key, score
from tuning.problem import TuningProblem, as_problem


class FrontResult(NamedTuple):
    points: list  #: one dict per weighting: gains, weights, held-out scores
    history: np.ndarray  #: (iterations, K) training loss of each point


def front_factors(k: int, low: float = 0.1, high: float = 10.0) -> np.ndarray:
    """The K multipliers of the success-side weights, log-spaced (1 when K = 1)."""
    if isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= 64:
        raise ValueError(f"a front needs between 1 and 64 points, got {k!r}")
    return np.ones(1) if k == 1 else np.geomspace(low, high, k)


@functools.lru_cache(maxsize=4)
def _front_step(objective, estimator, optimizer_settings: tuple):
    optimizer = make_optimizer(TuneConfig(**dict(optimizer_settings)))

    def one(u, opt_state, batch, weights, frozen, noise):
        g = estimator(objective, u, batch, noise_key(noise), weights)
        updates, new_state = optimizer.update(g.grad, opt_state, u)
        new_u = optax.apply_updates(u, updates)
        keep = lambda new, old: jnp.where(frozen, old, new)  # noqa: E731
        return keep(new_u, u), jax.tree_util.tree_map(keep, new_state, opt_state), g.loss

    return jax.jit(jax.vmap(one, in_axes=(0, 0, None, 0, 0, None))), jax.jit(jax.vmap(optimizer.init))


def tune_front(
    config: TuneConfig | TuningProblem = TuneConfig(),
    k: int = 8,
    *,
    nominal=None,
    hardware: Hardware | None = None,
    progress: bool = True,
    low: float = 0.1,
    high: float = 10.0,
) -> FrontResult:
    """Run the K weightings of ``config``'s problem (a :class:`~tuning.problem.TuningProblem`, or
    its settings with ``nominal`` and ``hardware``) as one batched optimization (see the module)."""
    from tqdm.auto import tqdm

    problem = as_problem(config, nominal, hardware)
    config = problem.config  # checked when the problem was made
    config.require_memory(copies=k)
    factors = front_factors(k, low, high)
    objective = problem.objective
    parametrization = problem.parametrization
    from hoopjax.control import Gains

    u0 = parametrization.inverse(Gains(*config.init))
    settings = tuple((name, getattr(config, name)) for name in ("learning_rate", "iters", "clip_norm"))
    step, init = _front_step(objective, estimator_for(config), settings)
    dtype = jnp.result_type(u0)
    U = jnp.tile(u0[None, :], (k, 1))
    states = init(U)
    weights = Weights(
        tail_weight=jnp.asarray(config.tail_weight * factors, dtype),
        failure_weight=jnp.asarray(config.failure_weight * factors, dtype),
    )
    U, states, weights = replicate((U, states, weights))
    best = best_iterate.init(U, (k,))
    frozen = np.zeros(k, bool)
    history = []
    batch, batch_draw = None, None
    if progress:
        tqdm.write(f"tune: compiling the front's step for {k} weightings x {config.n_train} rollouts "
                   f"x {objective.n_steps} steps (10-60 s)", file=sys.stderr)  # fmt: skip
    with tqdm(total=config.iters, disable=not progress, desc="front", unit="iter", leave=False) as bar:
        for it in range(config.iters):
            draw = it // config.resample_every if config.resample_every else 0
            if draw != batch_draw:
                batch, batch_draw = problem.training_batch(draw), draw
            U_before = U
            noise = gradient_noise(config, it)  # every weighting sees the same perturbations
            U, states, losses = step(U, states, batch, weights, replicate(jnp.asarray(frozen)), noise)
            losses = np.asarray(losses)
            history.append(losses)
            best = best_iterate.update(best, U_before, losses, it, active=~frozen)
            frozen |= best_iterate.exhausted(best, it, config.patience)
            bar.set_postfix(frozen=int(frozen.sum()))
            bar.update(1)
            if frozen.all():
                break
    points = []
    for i in range(k):
        gains = parametrization(best.u[i])
        scores = score(problem.held_out(gains))
        point_weights = {name: float(value[i]) for name, value in weights._asdict().items()}
        points.append({
            **gains_dict(gains),
            "weights": {**point_weights, "factor": float(factors[i])},
            "best_iteration": int(best.iteration[i]), "training_loss": float(best.value[i]),
            **scores,
        })  # fmt: skip
    return FrontResult(points=points, history=np.stack(history))


@functools.lru_cache(maxsize=4)
def _loss_program(objective):
    return jax.jit(lambda u, batch: loss(objective, u, batch))


def derivative_free_points(
    config: TuneConfig | TuningProblem,
    evaluations: int,
    *,
    nominal=None,
    hardware: Hardware | None = None,
    seed: int = 0,
) -> dict:
    """Random search and CMA-ES (:mod:`tuning.search`) on the front's unit-factor objective and
    training batch, from ``config.init``, ``evaluations`` loss evaluations each; name -> held-out
    point (as the front's)."""
    if isinstance(evaluations, bool) or not isinstance(evaluations, int) or evaluations < 1:
        raise ValueError(f"evaluations must be a positive integer, got {evaluations!r}")
    from hoopjax.control import Gains
    from tuning.search import cma_es, random_search

    problem = as_problem(config, nominal, hardware)
    parametrization = problem.parametrization
    batch = problem.training_batch(0)
    program = _loss_program(problem.objective)
    u0 = parametrization.inverse(Gains(*problem.config.init))
    f = lambda u: float(program(jnp.asarray(u, u0.dtype), batch))  # noqa: E731
    searches = {"random_search": random_search, "cma_es": cma_es}
    points = {}
    for name, run in searches.items():
        *_, (done, u, best) = run(f, np.asarray(u0), evaluations=evaluations, seed=seed)
        gains = parametrization(jnp.asarray(u, u0.dtype))
        points[name] = {
            **gains_dict(gains), "evaluations": int(done),
            "training_loss": float(best), **score(problem.held_out(gains)),
        }  # fmt: skip
    return points


def dominates(a: dict, b: dict) -> bool:
    """Whether held-out point ``a`` is at least as good as ``b`` on success and capped ISE."""
    return (
        a["val_success_rate"] >= b["val_success_rate"]
        and a["val_mean_capped_ise"] <= b["val_mean_capped_ise"]
    )
