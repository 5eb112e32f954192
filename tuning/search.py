"""Derivative-free baselines over the same feasible parametrization: random search and CMA-ES.

Both minimize the same training loss on the same fixed batch as the gradient
method, and report their best point after each block of evaluations, so that
the three can be compared at equal budget (counted in rollouts).
CMA-ES comes from the maintained ``cma`` package (a runtime dependency).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def random_search(
    loss: Callable, u0, *, evaluations: int, seed: int = 0, scale: float = 2.0, report_every: int = 10
):
    """Best of ``evaluations`` points u ~ u0 + N(0, scale^2 I).

    Yields (evaluations done, best u, best loss) every ``report_every`` evaluations.
    """
    rng = np.random.default_rng(seed)
    best_u, best = np.asarray(u0, float), float(loss(np.asarray(u0, float)))
    for i in range(1, evaluations + 1):
        u = np.asarray(u0, float) + scale * rng.standard_normal(3)
        value = float(loss(u))
        if np.isfinite(value) and value < best:
            best_u, best = u, value
        if i % report_every == 0 or i == evaluations:
            yield i, best_u, best


def cma_es(loss: Callable, u0, *, evaluations: int, seed: int = 0, sigma0: float = 1.0, popsize: int = 8):
    """CMA-ES (``cma.CMAEvolutionStrategy``); yields (evaluations done, best u, best loss) per generation."""
    import cma

    es = cma.CMAEvolutionStrategy(
        np.asarray(u0, float),
        sigma0,
        {"seed": seed + 1, "popsize": popsize, "verbose": -9, "maxfevals": evaluations},
    )
    done = 0
    while done < evaluations:
        xs = es.ask()
        values = [float(loss(np.asarray(x))) for x in xs]
        values = [v if np.isfinite(v) else 1e30 for v in values]
        es.tell(xs, values)
        done += len(xs)
        yield done, np.asarray(es.result.xbest), float(es.result.fbest)
