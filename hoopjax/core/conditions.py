r"""The paper's sufficient gain conditions (kICond) and (kpCond) (Madhushani, Maithripala and Berg,
Section II), for any plant's geometric PID given its constants:

.. math::

    0 < k_I < \frac{k_d^3 (1 - \delta^2)}{\mu}, \qquad
    k_p > \max\{k_1, k_2, 2\kappa k_d^2\},

    k_1 = \frac{k_I}{2k_d}\left(\sqrt{1 + \frac{16 r \kappa^2 k_d^2}{k_I}} - 1\right),

    k_2 = \frac{r k_I^2}{2k_d^4}\left(1 + \sqrt{1 + \frac{4k_d^3\,(k_I^2
          + 4\kappa k_d^3(1 + \kappa k_d^3))}{r k_I^3}}\right),

exactly as printed. Each plant's folder derives ``delta``, ``mu``, ``kappa`` and ``r`` from its
nominal model (its ``conditions.default_constants``; docs/model.md and docs/sphere.md). All
functions are pure and jittable (and differentiable in the gains).
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from hoopjax._pytree import is_concrete
from hoopjax._validate import describe, require_finite, require_positive
from hoopjax.core._gains import Gains
from hoopjax.core._rollout import DEFAULT_OMEGA_A_LIMIT

#: rad/s, the Corollary's bound k_X on the actuator speed: the rollouts' divergence bound, so that
#: the conditions and the success criterion speak of the same set.
DEFAULT_KX = DEFAULT_OMEGA_A_LIMIT


class Constants(NamedTuple):
    delta: jnp.ndarray
    mu: jnp.ndarray
    kappa: jnp.ndarray
    r: jnp.ndarray


class Bounds(NamedTuple):
    k1: jnp.ndarray
    k2: jnp.ndarray
    ki_max: jnp.ndarray
    kp_min: jnp.ndarray
    satisfied: jnp.ndarray


def check_overrides(*, kx=None, delta=None, mu=None, kappa=None, r=None) -> None:
    """What a plant's ``default_constants`` checks of the constants a caller gives (ValueError):
    ``kx``, ``mu``, ``kappa``, ``r`` positive and finite, ``delta`` in [0, 1)."""
    for name, value in (("kx", kx), ("mu", mu), ("kappa", kappa), ("r", r)):
        if value is not None:
            require_positive(name, value)
    if delta is not None:
        values = require_finite("delta", delta)
        if values is not None and not np.all((values >= 0) & (values < 1)):
            raise ValueError(f"delta must be in [0, 1), got {describe(values)}")


def ki_upper_bound(kd, c: Constants):
    """k_d^3 (1 - delta^2) / mu, the right side of (kICond)."""
    return kd**3 * (1.0 - c.delta**2) / c.mu


def k1_bound(kd, ki, c: Constants):
    return ki / (2.0 * kd) * (jnp.sqrt(1.0 + 16.0 * c.r * c.kappa**2 * kd**2 / ki) - 1.0)


def k2_bound(kd, ki, c: Constants):
    r"""k_2 in an algebraically equal form that does not overflow for large gains:

    ``a + sqrt(a^2 + r k_I (k_I^2/k_d^5 + 4 kappa/k_d^2 + 4 kappa^2 k_d))``, ``a = r k_I^2 / (2 k_d^4)``
    (the printed form's ``k_d^9 / k_I^3`` overflows at k_d = 1e35 in float64; this one does not).
    """
    a = c.r * ki**2 / (2.0 * kd**4)
    return a + jnp.sqrt(a**2 + c.r * ki * (ki**2 / kd**5 + 4.0 * c.kappa / kd**2 + 4.0 * c.kappa**2 * kd))


def kp_lower_bounds(kd, ki, c: Constants):
    """(k_1, k_2, 2 kappa k_d^2): (kpCond) needs k_p above all three."""
    return k1_bound(kd, ki, c), k2_bound(kd, ki, c), 2.0 * c.kappa * kd**2


def bounds(gains: Gains, c: Constants) -> Bounds:
    """k_1, k_2, the k_I upper bound, the k_p lower bound, and whether both conditions hold.

    Concrete gains must be finite and k_d positive (``ValueError`` otherwise: the bounds are
    functions of k_d, undefined for k_d <= 0); a k_p or k_I of either sign is judged by the
    inequalities (``satisfied`` False). Traced gains are not checked.
    """
    if is_concrete(gains):
        for name in ("kp", "kd", "ki"):
            value = np.asarray(getattr(gains, name), dtype=float)
            if not np.all(np.isfinite(value)):
                raise ValueError(f"gains: {name} must be finite, got {getattr(gains, name)!r}")
        if not np.all(np.asarray(gains.kd, dtype=float) > 0):
            raise ValueError(f"gains: kd must be positive (the bounds are functions of it), got {gains.kd!r}")
    k1, k2, k3 = kp_lower_bounds(gains.kd, gains.ki, c)
    kp_min = jnp.maximum(jnp.maximum(k1, k2), k3)
    ki_max = ki_upper_bound(gains.kd, c)
    satisfied = (gains.kd > 0) & (gains.ki > 0) & (gains.ki < ki_max) & (gains.kp > kp_min)
    return Bounds(k1=k1, k2=k2, ki_max=ki_max, kp_min=kp_min, satisfied=satisfied)
