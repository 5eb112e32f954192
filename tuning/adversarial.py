r"""Min-max tuning: worst-case plant search and tuning, in alternation.

Round r = 0, ..., R - 1:

1. search the box for the plants on which the current gains do worst:
   ``starts`` projected gradient ascents at once (:func:`tuning.falsify.search`,
   the search of ``hoopjax falsify``);
2. the *pool*: the ``starts`` worst plants among those found and the previous
   pool, all scored at the current gains;
3. tune for ``ceil(iters / R)`` iterations on the random training batch with
   its last ``starts`` plants replaced by the pool, continuing Adam's state and
   schedule: the same number of rollouts per iteration as the plain tuner, so
   the same compiled step, and the worst plants found weigh
   ``starts / n_train`` of the loss. The round's result is its iterate with
   the lowest training loss, from which the next round continues.

After the last round one more search scores the last result. The reported
gains are the round result whose searched worst cost is lowest: the minimum
over the rounds of the maximum over the plants found.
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
from tuning.config import TuneConfig
from tuning.falsify import point_costs, search
from tuning.objective import Batch, default_training_distribution, replicate, shard
from tuning.optimize import gradient_noise, make_objective, make_optimizer, train_step, training_batch

SEARCH_SEED_OFFSET = 3_000_017  #: the rounds' searches draw their starts apart from every batch


class AdversarialResult(NamedTuple):
    gains: Gains  #: the round result with the lowest searched worst cost
    rounds: list  #: per round: gains at its start and end, searched worst costs, pool cost
    history: list  #: per iteration, as :func:`tuning.optimize.tune`'s
    chosen_round: int


def with_pool(batch: Batch, box, z, noise_key) -> Batch:
    """``batch`` with its last ``len(z)`` plants replaced by those at cube points ``z`` (their
    sensor-noise key: the search's), split over the devices as the batch was."""
    kept = batch.size - int(jnp.shape(z)[0])
    pool = jax.vmap(lambda point: box.at(point, jnp.result_type(batch.samples.beta)))(z)
    samples = jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a[:kept], b]), batch.samples, pool)
    keys = jnp.concatenate([batch.keys[:kept], jnp.stack([noise_key] * int(jnp.shape(z)[0]))])
    return shard(Batch(samples=samples, keys=keys))


def tune_adversarial(
    config: TuneConfig = TuneConfig(),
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
    """Alternate worst-case search and tuning (see the module) for ``config``'s problem.

    ``iters_per_round``: tuning iterations after each search (default ``ceil(config.iters /
    rounds)``; all of them together at most ``config.iters``, the optimizer's schedule)."""
    from tqdm.auto import tqdm

    config.validate()
    per_round = math.ceil(config.iters / rounds) if iters_per_round is None else iters_per_round
    checks = (
        ("rounds", rounds),
        ("starts", starts),
        ("search_iters", search_iters),
        ("iters_per_round", per_round),
    )
    for name, value in checks:
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 100_000:
            raise ValueError(f"{name} must be an integer between 1 and 100000, got {value!r}")
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"step must be positive and finite, got {step!r}")
    if starts >= config.n_train:
        raise ValueError(f"starts ({starts}) must be below n_train ({config.n_train}): the pool replaces "
                         "that many of the training batch's plants")  # fmt: skip
    objective = make_objective(config, nominal, hardware)
    param = objective.parametrization
    box = default_training_distribution(objective.nominal, config.spread, config.beta_deg)
    optimizer = make_optimizer(config)
    u = param.inverse(Gains(*config.init))
    opt_state = optimizer.init(u)
    train = train_step(objective, config)
    u, opt_state = replicate((u, opt_state))
    base = training_batch(config, 0, objective.nominal)
    pool_z, log, history, candidates_done = None, [], [], []
    it = 0
    if progress:
        tqdm.write(f"tune: {rounds} rounds of a worst-case search ({starts} starts x {search_iters} steps) "
                   f"and {per_round} tuning iterations on {config.n_train - starts} + {starts} rollouts "
                   "(compiling both, 20-120 s)", file=sys.stderr)  # fmt: skip
    bar = tqdm(total=rounds, disable=not progress, desc="adversarial", unit="round", leave=False)
    for r in range(rounds + 1):
        gains = param(u)
        seed = config.seed + SEARCH_SEED_OFFSET + r
        z, cost, _ = search(gains, objective, box, starts=starts, iters=search_iters, step=step, seed=seed)
        worst = float(np.max(cost))
        if r > 0:
            log[-1]["searched_worst_cost_after"] = worst
            candidates_done.append((worst, r - 1, u))
        if r == rounds:
            break
        points = z if pool_z is None else jnp.concatenate([pool_z, z])
        scores = np.concatenate([point_costs(gains, objective, box, points[i : i + starts], seed, step)
                                 for i in range(0, points.shape[0], starts)])  # fmt: skip
        pool_z = points[np.argsort(-np.where(np.isfinite(scores), scores, np.inf))[:starts]]
        batch = with_pool(base, box, pool_z, jax.random.key(seed))
        start_gains = {k: float(getattr(gains, k)) for k in ("kp", "kd", "ki")}
        best = (u, float("inf"))
        for _ in range(per_round):
            if it >= config.iters:
                break
            u_before = u
            u, opt_state, g = train(u, opt_state, batch, gradient_noise(config, it))
            if float(g.loss) < best[1]:
                best = (u_before, float(g.loss))
            current = param(u_before)
            history.append({"iter": it, "round": r, "loss": float(g.loss),
                            **{k: float(getattr(current, k)) for k in ("kp", "kd", "ki")},
                            "grad_norm": float(jnp.linalg.norm(g.grad))})  # fmt: skip
            it += 1
        u = best[0]
        end = param(u)
        log.append({
            "round": r, "gains_at_start": start_gains,
            "gains_at_end": {k: float(getattr(end, k)) for k in ("kp", "kd", "ki")},
            "searched_worst_cost_before": worst,
            "pool_mean_cost": float(np.mean(np.sort(scores)[::-1][:starts])),
            "best_training_loss": best[1],
        })  # fmt: skip
        bar.update(1)
    bar.close()
    _, chosen, u_chosen = min(candidates_done, key=lambda c: c[0])
    return AdversarialResult(gains=param(u_chosen), rounds=log, history=history, chosen_round=chosen)


__all__ = ["AdversarialResult", "tune_adversarial", "with_pool"]
