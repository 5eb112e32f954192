"""Pytree helpers shared by the parameter, gain and state containers."""

from __future__ import annotations

import dataclasses
import sys

import jax
import jax.numpy as jnp
import numpy as np

if sys.version_info >= (3, 11):
    from typing import dataclass_transform
else:  # Python 3.10: type checkers read the decorator from typing_extensions; at run time it is inert

    def dataclass_transform(**_):
        return lambda decorator: decorator


def static_field(default=dataclasses.MISSING):
    """A dataclass field that is static under jit (hashable metadata)."""
    return dataclasses.field(default=default, metadata={"static": True})


@dataclass_transform(frozen_default=True, field_specifiers=(dataclasses.field, static_field))
def pytree_dataclass(cls):
    """Freeze ``cls`` as a dataclass and register it with ``jax.tree_util``.

    Fields declared with ``dataclasses.field(metadata={"static": True})`` are
    static (part of the jit cache key); every other field is a pytree child.
    """
    cls = dataclasses.dataclass(frozen=True)(cls)
    return jax.tree_util.register_dataclass(cls)


def is_concrete(tree) -> bool:
    """True when no leaf of ``tree`` is a tracer, so values can be inspected."""
    return not any(isinstance(leaf, jax.core.Tracer) for leaf in jax.tree_util.tree_leaves(tree))


def depending_on(tree, sources):
    """``tree``, its values bit for bit, made to depend on every floating leaf of ``sources`` for
    JAX's transformations: each strongly typed floating leaf passes through a select whose
    predicate is always false and whose other branch is an exact zero built from empty slices of
    ``sources`` (no arithmetic on their values). Weakly typed leaves (Python numbers) and
    non-floating ones (counters, PRNG keys) are returned as they are.

    For the initial carry of a ``lax.scan`` whose floating leaves all come to depend on what is
    differentiated or batched (the loop's state on the plant's parameters): scan's
    forward-differentiation rule then finds the carry's derivatives at its first pass instead of
    re-tracing the body until they settle (a quarter less tracing of the tuning gradients'
    programs), and its batching rule finds those leaves batched. XLA folds the select away.
    """
    leaves = [x for x in jax.tree_util.tree_leaves(sources) if is_floating(x)]
    if not leaves:
        return tree
    zero = sum(jnp.sum(jnp.ravel(x)[:0]) for x in leaves)
    never = jnp.zeros((), bool)

    def leaf(x):
        if not is_floating(x) or isinstance(x, (int, float)) or jax.typeof(x).weak_type:
            return x
        dtype = jnp.result_type(x)
        return jax.lax.select(never, jnp.broadcast_to(zero.astype(dtype), jnp.shape(x)), x)

    return jax.tree_util.tree_map(leaf, tree)


def is_floating(x) -> bool:
    """Whether ``x``'s dtype is a floating one."""
    return jnp.issubdtype(jnp.result_type(x), jnp.floating)


def cast_floats(tree, dtype):
    """Cast every floating (or Python scalar) leaf of ``tree`` to ``dtype``."""

    if not jnp.issubdtype(jnp.dtype(dtype), jnp.floating):
        raise ValueError(f"cast_floats casts to a floating dtype, got {jnp.dtype(dtype)}")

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
    try:
        dtype = jnp.dtype(jnp.float32 if dtype is None else dtype)
    except TypeError:
        raise ValueError(f"dtype must be float32 or float64, got {dtype!r}") from None
    if dtype not in (jnp.float32, jnp.float64):
        # float16 and bfloat16 cannot count the steps of a rollout: t = k dt repeats itself.
        raise ValueError(f"dtype must be float32 or float64, got {dtype}")
    if dtype == jnp.float64 and not jax.config.jax_enable_x64:
        raise ValueError(
            "float64 requested but JAX runs in 32-bit mode; call "
            'jax.config.update("jax_enable_x64", True) before using hoopjax'
        )
    return dtype


def stack(trees):
    """Stack a sequence of same-structure pytrees into one batched pytree (leading axis)."""
    return jax.tree_util.tree_map(lambda *leaves: jnp.stack([jnp.asarray(x) for x in leaves]), *trees)


def batch(tree, values: dict):
    """``tree`` (a closed loop, plant, controller, any pytree of dataclasses and NamedTuples)
    batched along a new leading axis: the leaves named in ``values`` take the given arrays,
    every other leaf is repeated, so ``jax.vmap(f)(batch(...))`` needs no ``in_axes`` tree.

    ``values`` maps dotted attribute paths to arrays of equal length N, e.g.
    ``batch(system, {"plant.beta": betas, "plant.params.m_h": masses, "controller.gains.kp": kps})``.
    """
    import jax.numpy as jnp

    if not values:
        raise ValueError(
            "batch needs at least one path: {'plant.beta': betas, 'plant.params.m_h': masses, ...}"
        )
    arrays = {path: jnp.asarray(v) for path, v in values.items()}
    sizes = {path: (a.shape[0] if a.ndim else None) for path, a in arrays.items()}
    if any(n is None for n in sizes.values()) or len(set(sizes.values())) != 1:
        raise ValueError(f"every batched value needs the same leading length, got {sizes}")
    n = next(iter(sizes.values()))
    for path in arrays:
        _get(tree, path)  # an unknown path is an error before any work
    repeated = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(jnp.asarray(x), (n, *jnp.shape(x))), tree)
    for path, array in arrays.items():
        old = _get(tree, path)
        if not jax.tree_util.treedef_is_leaf(jax.tree_util.tree_structure(old)):
            raise ValueError(f"{path} is not a leaf (it holds {type(old).__name__}); name one of its fields")
        if array.shape[1:] != jnp.shape(old):
            raise ValueError(f"{path}: each value must have shape {jnp.shape(old)}, got {array.shape[1:]}")
        repeated = _set(repeated, path.split("."), array)
    return repeated


def get_at(tree, path: str):
    """The node at the dotted attribute ``path`` of ``tree`` (``"plant.params.m_h"``); ValueError
    naming the fields there otherwise."""
    return _get(tree, path)


def set_at(tree, path: str, value):
    """``tree`` with the node at the dotted ``path`` replaced by ``value`` (checked to exist)."""
    _get(tree, path)
    return _set(tree, path.split("."), value)


def _get(tree, path: str):
    node = tree
    for i, name in enumerate(path.split(".")):
        if not hasattr(node, name) or name.startswith("_"):
            fields = _field_names(node)
            where = ".".join(path.split(".")[:i]) or type(tree).__name__
            raise ValueError(f"{path}: {where} has no field {name!r}; it has {', '.join(fields) or 'none'}")
        node = getattr(node, name)
    return node


def _field_names(node) -> list[str]:
    if dataclasses.is_dataclass(node):
        return [f.name for f in dataclasses.fields(node) if not f.metadata.get("static")]
    return list(getattr(node, "_fields", ()))


def _set(node, names: list[str], value):
    head, *rest = names
    new = value if not rest else _set(getattr(node, head), rest, value)
    if dataclasses.is_dataclass(node):
        return dataclasses.replace(node, **{head: new})
    return node._replace(**{head: new})
