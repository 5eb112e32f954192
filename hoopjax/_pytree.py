"""Pytree helpers shared by the parameter, gain and state containers."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np


def pytree_dataclass(cls):
    """Freeze ``cls`` as a dataclass and register it with ``jax.tree_util``.

    Fields declared with ``dataclasses.field(metadata={"static": True})`` are
    static (part of the jit cache key); every other field is a pytree child.
    """
    cls = dataclasses.dataclass(frozen=True)(cls)
    return jax.tree_util.register_dataclass(cls)


def static_field(default=dataclasses.MISSING):
    """A dataclass field that is static under jit (hashable metadata)."""
    return dataclasses.field(default=default, metadata={"static": True})


def is_concrete(tree) -> bool:
    """True when no leaf of ``tree`` is a tracer, so values can be inspected."""
    return not any(isinstance(leaf, jax.core.Tracer) for leaf in jax.tree_util.tree_leaves(tree))


def cast_floats(tree, dtype):
    """Cast every floating (or Python scalar) leaf of ``tree`` to ``dtype``."""

    def cast(leaf):
        if isinstance(leaf, (bool, np.bool_)):
            return leaf
        if isinstance(leaf, (int, float)) or jnp.issubdtype(jnp.result_type(leaf), jnp.floating):
            return jnp.asarray(leaf, dtype=dtype)
        return leaf

    return jax.tree_util.tree_map(cast, tree)


def resolve_dtype(dtype=None):
    """The float dtype to compute in: float32 by default, float64 on request.

    float64 needs ``jax.config.update("jax_enable_x64", True)`` first; asking
    for it without that is an error rather than a silent downcast.
    """
    dtype = jnp.dtype(jnp.float32 if dtype is None else dtype)
    if not jnp.issubdtype(dtype, jnp.floating):
        raise ValueError(f"dtype must be a floating type, got {dtype}")
    if dtype == jnp.float64 and not jax.config.jax_enable_x64:
        raise ValueError(
            "float64 requested but JAX runs in 32-bit mode; call "
            'jax.config.update("jax_enable_x64", True) before using hoopjax'
        )
    return dtype


def stack(trees):
    """Stack a sequence of same-structure pytrees into one batched pytree (leading axis)."""
    return jax.tree_util.tree_map(lambda *leaves: jnp.stack([jnp.asarray(x) for x in leaves]), *trees)
