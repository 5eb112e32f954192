"""Saturation, hard or smooth: the one clipping rule every actuator limit uses."""

from __future__ import annotations

import jax.numpy as jnp


def saturate(x, low, high, smooth: bool):
    r"""``x`` limited to ``[low, high]``.

    Hard: ``clip(x, low, high)`` (gradient zero outside). Smooth:
    ``c + h tanh((x - c) / h)`` with centre ``c`` and half-width ``h``: equal to
    ``x`` to first order at the centre, never outside the interval, and with a
    gradient ``sech^2`` that stays informative where the hard clip's is zero.
    """
    if smooth:
        centre, half = 0.5 * (low + high), 0.5 * (high - low)
        return centre + half * jnp.tanh((x - centre) / half)
    return jnp.clip(x, low, high)


def limit_torque(command, tau_max, smooth: bool):
    """|tau| <= tau_max (None: no limit, the command passes unchanged)."""
    if tau_max is None:
        return command
    return saturate(command, -tau_max, tau_max, smooth)
