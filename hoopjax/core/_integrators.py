r"""Fixed-step explicit Runge-Kutta integration of pytree-valued ODEs."""

from __future__ import annotations

import jax


def rk4_step(vector_field, y, t, dt):
    r"""One classical 4th-order Runge-Kutta step of ``y' = f(y, t)``.

    ``vector_field(y, t) -> (dy, aux)``; ``y`` and ``dy`` are pytrees of the
    same structure. Returns ``(y(t + dt), aux)`` with ``aux`` from the first
    stage, i.e. evaluated at ``(y, t)`` (so a rollout records it for free).

    .. math:: k_1 = f(y, t),\ k_2 = f(y + \tfrac{h}{2}k_1, t + \tfrac{h}{2}),\
              k_3 = f(y + \tfrac{h}{2}k_2, t + \tfrac{h}{2}),\ k_4 = f(y + h k_3, t + h)

    .. math:: y(t+h) = y + \tfrac{h}{6}(k_1 + 2k_2 + 2k_3 + k_4)
    """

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
