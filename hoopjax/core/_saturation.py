"""Saturation, hard or smooth: the one clipping rule every actuator limit uses."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from hoopjax._validate import require_positive

#: Limits and motor constants above this are refused: float32 arithmetic would overflow on them.
MAX_PARAMETER = 1e30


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
    if smooth:  # the symmetric form, exact at zero
        return tau_max * jnp.tanh(command / tau_max)
    return jnp.clip(command, -tau_max, tau_max)


def require_limit(name: str, value) -> None:
    """A limit must be positive and finite, and small enough for float32 arithmetic."""
    array = require_positive(name, value)
    if array is not None and np.any(array > MAX_PARAMETER):
        raise ValueError(f"{name} = {array.max():g} is too large to compute with (at most {MAX_PARAMETER:g})")
