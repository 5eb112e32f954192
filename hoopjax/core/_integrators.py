r"""Fixed-step explicit Runge-Kutta integration of pytree-valued ODEs."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from hoopjax._pytree import depending_on, is_floating


def rk4_step(vector_field, y, t, dt, *, rolled: bool = False):
    r"""One classical 4th-order Runge-Kutta step of ``y' = f(y, t)``.

    ``vector_field(y, t) -> (dy, aux)``; ``y`` and ``dy`` are pytrees of the
    same structure. Returns ``(y(t + dt), aux)`` with ``aux`` from the first
    stage, i.e. evaluated at ``(y, t)`` (so a rollout records it for free).

    .. math:: k_1 = f(y, t),\ k_2 = f(y + \tfrac{h}{2}k_1, t + \tfrac{h}{2}),\
              k_3 = f(y + \tfrac{h}{2}k_2, t + \tfrac{h}{2}),\ k_4 = f(y + h k_3, t + h)

    .. math:: y(t+h) = y + \tfrac{h}{6}(k_1 + 2k_2 + 2k_3 + k_4)

    ``rolled``: the four stages as one loop (:func:`rk4_step_rolled`), so the vector field is
    traced and compiled once instead of four times; for a large field (the sphere's).
    """
    if rolled:
        return rk4_step_rolled(vector_field, y, t, dt)

    def axpy(a, x, z):
        return jax.tree_util.tree_map(lambda xi, zi: zi + a * xi, x, z)

    k1, aux = vector_field(y, t)
    k2, _ = vector_field(axpy(dt / 2, k1, y), t + dt / 2)
    k3, _ = vector_field(axpy(dt / 2, k2, y), t + dt / 2)
    k4, _ = vector_field(axpy(dt, k3, y), t + dt)
    y_next = jax.tree_util.tree_map(
        lambda yi, a, b, c, d: yi + dt / 6 * (a + 2 * b + 2 * c + d), y, k1, k2, k3, k4
    )
    return y_next, aux


def rk4_step_rolled(vector_field, y, t, dt):
    r""":func:`rk4_step` with its four stages as one ``lax.scan``: the same arithmetic in the
    same order, with the vector field traced and compiled once instead of four times.

    Stage ``i`` evaluates ``k_i = f(y_i, t + c_i h)`` (``c = 0, 1/2, 1/2, 1``; ``y_1 = y``
    itself), adds it to the sum ``((k_1 + 2 k_2) + 2 k_3) + k_4`` in the closed form's order, and
    forms the next stage's ``y_{i+1} = y + c_{i+1} h k_i``. Each stage's constants are rounded to
    each leaf's dtype, as the closed form's Python floats are, and the stage states keep ``y``'s
    dtypes (the loop's carry). The results equal the closed form's to rounding, not bit for bit
    (XLA compiles the field inside the loop differently; one float32 ulp after tens of steps).

    ``y``'s leaves are floating arrays. The field sees the stage time as an array (a tracer, so
    no Python branching on it): a Python-number ``t`` is taken in the dtype of ``y``'s widest
    leaf.

    Worth it for a field of a few hundred operations per stage: the sphere's closed loop traces
    about twice as fast and compiles 1.3-2.5x as fast; it runs about as fast at 64 rollouts and
    up to 1.5x faster at 1 and 4,096 (runs taken in turn with the closed form). The hoop keeps
    the closed form: at 4,096 rollouts its cheap field ran 7 % slower in the loop.
    """
    leaves = jax.tree_util.tree_leaves(y)
    if not all(is_floating(leaf) for leaf in leaves):
        raise ValueError("rk4_step(rolled=True) integrates floating leaves only")
    if not isinstance(t, jax.Array | np.ndarray):
        t = jnp.asarray(t, jnp.result_type(*leaves))
    dtype = jnp.result_type(float)  # the widest float: rounded per leaf below
    times = jnp.asarray([0.0, dt / 2, dt / 2, dt], dtype)
    weights = jnp.asarray([1.0, 2.0, 2.0, 1.0], dtype)
    next_offsets = jnp.asarray([dt / 2, dt / 2, dt, 0.0], dtype)

    def rounded(constant, like):
        return constant.astype(jnp.result_type(like))

    def stage(carry, constants):
        first, total, y_stage = carry
        time, weight, next_offset = constants
        k, aux = vector_field(y_stage, t + rounded(time, t))
        total = jax.tree_util.tree_map(
            lambda s, ki: jnp.where(first, ki, s + rounded(weight, ki) * ki).astype(s.dtype), total, k
        )
        y_stage = jax.tree_util.tree_map(
            lambda yi, ki: (yi + rounded(next_offset, ki) * ki).astype(yi.dtype), y, k
        )
        return (jnp.zeros((), bool), total, y_stage), aux

    total = jax.tree_util.tree_map(lambda yi: jnp.zeros(jnp.shape(yi), jnp.result_type(yi)), y)
    total = depending_on(total, y)  # traced once by scan's rules (hoopjax._pytree.depending_on)
    (_, total, _), aux = jax.lax.scan(stage, (jnp.ones((), bool), total, y), (times, weights, next_offsets))
    y_next = jax.tree_util.tree_map(lambda yi, s: yi + dt / 6 * s, y, total)
    return y_next, jax.tree_util.tree_map(lambda a: a[0], aux)
