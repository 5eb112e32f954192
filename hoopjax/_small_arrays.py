"""Sums and maxima over the few elements of one rollout's small arrays (a 3-vector's components,
a quaternion's, a vector command's motors), written out term by term.

Under ``vmap`` such a reduction runs over minor axes of length 3 or 4, and XLA's CPU backend
hands each one to a library call of its own (a YNNPACK fusion) instead of fusing it with the
arithmetic around it: on the sphere's closed loop those calls, and the fusions they cut in
pieces, halved its speed (docs/performance.md). Written as operations on slices, they fuse.
The terms are combined left to right, in the reduction's order; a scalar is returned as it is,
so the hoop's scalar signals pass unchanged.
"""

from __future__ import annotations

import functools
import operator

import jax.numpy as jnp
import numpy as np


def _elements(x):
    x = jnp.asarray(x)
    return [x[index] for index in np.ndindex(x.shape)]


def sum_of(x):
    """The sum of every element of the small array ``x``, written out."""
    return functools.reduce(operator.add, _elements(x))


def max_of(x):
    """The largest element of the small array ``x``, written out (NaN if any element is NaN)."""
    return functools.reduce(jnp.maximum, _elements(x))


def dot(u, v):
    """``u . v`` over the last axis (leading axes broadcast), written out."""
    w = u * v
    return functools.reduce(operator.add, [w[..., i] for i in range(w.shape[-1])])
