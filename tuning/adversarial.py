r"""Min-max tuning: worst-case plant search and tuning, in alternation.

Round r = 0, ..., R - 1:

1. search the box for the plants on which the current gains do worst:
   ``starts`` projected gradient ascents at once (:func:`tuning.falsify.search`,
   the search of ``hoopjax falsify``);
2. the *pool*: the ``starts`` worst plants among those found and the previous
   pool, all scored at the current gains;
3. tune for ``iters // R`` iterations on the random training batch with
   its last ``starts`` plants replaced by the pool, continuing Adam's state and
   schedule: the same number of rollouts per iteration as the plain tuner, so
   the same compiled step, and the worst plants found weigh
   ``starts / n_train`` of the loss. The round's result is its iterate with
   the lowest training loss, from which the next round continues.

After the last round one more search looks at the last result. Every round
result is then scored against every plant any of the searches found, and
the reported gains are the round result whose worst cost there is lowest:
the minimum over the rounds of the maximum over the plants found.
"""

from __future__ import annotations

import math
import sys
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hoopjax.control import Gains
from hoopjax.simulation import Hardware
from tuning import best as best_iterate
from tuning.config import TuneConfig
from tuning.falsify import point_costs, search
from tuning.objective import Batch, replicate, shard
from tuning.optimize import gains_dict, gradient_noise, make_optimizer, train_step
from tuning.problem import TuningProblem, as_problem

SEARCH_SEED_OFFSET = 3_000_017  #: the rounds' searches draw their starts apart from every batch


class AdversarialResult(NamedTuple):
    gains: Gains  #: the round result with the lowest worst cost over all the plants found
    rounds: list  #: per round: gains at its start and end, searched worst costs, pool cost
    history: list  #: per iteration, as :func:`tuning.optimize.tune`'s
    chosen_round: int


def with_pool(batch: Batch, box, z, noise_key) -> Batch:
    """``batch`` with its last ``len(z)`` plants replaced by those at cube points ``z`` (their
    sensor-noise key: the search's), split over the devices as the batch was."""
    kept = batch.size - int(jnp.shape(z)[0])
    pool = jax.vmap(lambda point: box.case(box.at(point, batch.dtype)))(z)
    cases = jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a[:kept], b]), batch.cases, pool)
    keys = jnp.concatenate([batch.keys[:kept], jnp.stack([noise_key] * int(jnp.shape(z)[0]))])
    return shard(Batch(cases=cases, keys=keys))


def tune_adversarial(
    config: TuneConfig | TuningProblem = TuneConfig(),
    *,
    rounds: int = 4,
    starts: int = 16,
    search_iters: int = 10,
    step: float = 0.1,
    iters_per_round: int | None = None,
    nominal=None,
    hardware: Hardware | None = None,
    progress: bool = True,
) -> AdversarialResult:
    """Alternate worst-case search and tuning (see the module) for ``config``'s problem (a
    :class:`~tuning.problem.TuningProblem`, or its settings with ``nominal`` and ``hardware``).

    ``iters_per_round``: tuning iterations after each search (default ``config.iters //
    rounds``; all of them together at most ``config.iters``, the length of the optimizer's
    schedule). Adam's moments carry on from each round's last iterate while the next round
    starts from its best. Every round result is scored against every plant any search found
    (one sensor-noise key for all), so the choice between rounds does not depend on which
    search happened to look where.
    """
    from tqdm.auto import tqdm

    problem = as_problem(config, nominal, hardware)
    config = problem.config  # checked when the problem was made
    if config.resample_every:
        raise ValueError("min-max tuning keeps one training batch: resample_every must be 0")
    if iters_per_round is None and isinstance(rounds, int) and rounds > config.iters:
        raise ValueError(f"rounds ({rounds}) exceed iters ({config.iters}): a round needs an iteration")
    per_round = config.iters // rounds if iters_per_round is None else iters_per_round
    checks = {"rounds": rounds, "starts": starts, "search_iters": search_iters, "iters_per_round": per_round}
    for name, value in checks.items():
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 100_000:
            raise ValueError(f"{name} must be an integer between 1 and 100000, got {value!r}")
    if rounds * per_round > config.iters:
        raise ValueError(f"{rounds} rounds of {per_round} iterations exceed iters ({config.iters}), the "
                         "optimizer's schedule")  # fmt: skip
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"step must be positive and finite, got {step!r}")
    if starts >= config.n_train:
        raise ValueError(f"starts ({starts}) must be below n_train ({config.n_train}): the pool replaces "
                         "that many of the training batch's plants")  # fmt: skip
    objective, param, box = problem.objective, problem.parametrization, problem.distribution
    optimizer = make_optimizer(config)
    u = param.inverse(Gains(*config.init))
    opt_state = optimizer.init(u)
    train = train_step(objective, config)
    u, opt_state = replicate((u, opt_state))
    base = problem.training_batch(0)
    noise_seed = config.seed + SEARCH_SEED_OFFSET

    def costs_at(gains, points):
        """Costs of ``gains`` at cube points (in chunks of ``starts``: the search's own program);
        a non-finite cost counts as the worst there is."""
        values = point_costs(gains, objective, box, points, noise_seed, chunk=starts, target="cost")
        return np.where(np.isfinite(values), values, np.inf)

    pool_z, found, log, history, results = None, [], [], [], []
    it = 0
    if progress:
        tqdm.write(f"tune: {rounds} rounds of a worst-case search ({starts} starts x {search_iters} steps) "
                   f"and {per_round} tuning iterations on {config.n_train - starts} + {starts} rollouts "
                   "(compiling both, 20-120 s)", file=sys.stderr)  # fmt: skip
    bar = tqdm(total=rounds, disable=not progress, desc="adversarial", unit="round", leave=False)

    def searched(u):  # float32, as falsify searches: one program per search for every round
        return jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float32), param(u))

    for r in range(rounds + 1):
        gains = searched(u)
        z, cost, _ = search(gains, objective, box, starts=starts, iters=search_iters, step=step,
                            seed=noise_seed + r, target="cost")  # fmt: skip
        found.append(z)
        worst = float(np.max(np.where(np.isfinite(cost), cost, np.inf)))
        if r > 0:
            log[-1]["searched_worst_cost_after"] = worst
        if r == rounds:
            break
        points = z if pool_z is None else jnp.concatenate([pool_z, z])
        scores = costs_at(gains, points)
        # The worst plants, a non-finite cost last: such a plant would poison the loss.
        order = np.argsort(-np.where(np.isfinite(scores), scores, -np.inf), kind="stable")[:starts]
        pool_z = points[order]
        batch = with_pool(base, box, pool_z, jax.random.key(noise_seed))
        start_gains = gains_dict(param(u))
        best = best_iterate.init(u)
        for _ in range(per_round):
            u_before = u
            u, opt_state, g = train(u, opt_state, batch, gradient_noise(config, it))
            best = best_iterate.update(best, u_before, float(g.loss), it)
            history.append({"iter": it, "round": r, "loss": float(g.loss), **gains_dict(param(u_before)),
                            "grad_norm": float(jnp.linalg.norm(g.grad))})  # fmt: skip
            it += 1
        u = best.u
        results.append(u)
        log.append({
            "round": r, "gains_at_start": start_gains, "gains_at_end": gains_dict(param(u)),
            "searched_worst_cost_before": worst, "pool_mean_cost": float(np.mean(scores[order])),
            "pool": [box_point(box, point) for point in np.asarray(pool_z)],
            "best_training_loss": float(best.value),
        })  # fmt: skip
        bar.update(1)
    bar.close()
    everything = jnp.concatenate(found)
    for entry, u_r in zip(log, results, strict=True):
        entry["worst_cost_over_all_found"] = float(np.max(costs_at(searched(u_r), everything)))
    chosen = min(range(rounds), key=lambda i: log[i]["worst_cost_over_all_found"])
    return AdversarialResult(gains=param(results[chosen]), rounds=log, history=history, chosen_round=chosen)


def box_point(box, z) -> dict:
    """A cube point as the plant and incline it stands for (``z`` kept, for reruns)."""
    return {**box.report(box.at(jnp.asarray(z))), "z": [float(v) for v in z]}


__all__ = ["AdversarialResult", "tune_adversarial", "with_pool"]
