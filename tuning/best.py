"""The best iterate so far, and patience: the bookkeeping every search loop shares.

``tune``, the trade-off front (K runs at once), min-max tuning and the worst-case search all
keep the iterate with the best value seen and, some, stop a run that has not improved for
``patience`` iterations. This is that bookkeeping, once, as a pure ``init``/``update`` pair
(optax's shape): a :class:`BestIterate` of K runs at once (``shape=(K,)``) or of one
(``shape=()``). Values are compared as given, so the chosen iterate is the one the loop
itself would have chosen.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np


class BestIterate(NamedTuple):
    """The best ``u`` of each run so far, its value, and the iteration it came from (-1: none)."""

    u: jnp.ndarray
    value: np.ndarray
    iteration: np.ndarray


def init(u, shape: tuple = (), *, maximize: bool = False) -> BestIterate:
    """No iterate yet: ``u`` stands in until the first update; the value is +inf (or -inf)."""
    return BestIterate(
        u=u, value=np.full(shape, -np.inf if maximize else np.inf), iteration=np.full(shape, -1)
    )


def update(
    best: BestIterate, u, value, iteration: int, *, maximize: bool = False, active=True
) -> BestIterate:
    """``best`` with the runs whose ``value`` (at ``u``, iteration ``iteration``) beats their best
    replaced; ``active``: the runs that may still improve (frozen ones keep theirs)."""
    value = np.asarray(value)
    better = (value > best.value if maximize else value < best.value) & np.asarray(active)
    mask = jnp.asarray(better).reshape(better.shape + (1,) * (jnp.ndim(u) - better.ndim))
    return BestIterate(
        u=jnp.where(mask, u, best.u),
        value=np.where(better, value, best.value),
        iteration=np.where(better, iteration, best.iteration),
    )


def exhausted(best: BestIterate, iteration: int, patience: int) -> np.ndarray:
    """Whether each run has gone ``patience`` iterations without a better value after
    ``iteration`` (patience 0: never)."""
    return np.asarray(patience > 0) & (iteration - best.iteration >= patience)
