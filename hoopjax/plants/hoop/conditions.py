r"""The paper's sufficient gain conditions (kICond) and (kpCond), Section II.

.. math::

    0 < k_I < \frac{k_d^3 (1 - \delta^2)}{\mu}, \qquad
    k_p > \max\{k_1, k_2, 2\kappa k_d^2\},

    k_1 = \frac{k_I}{2k_d}\left(\sqrt{1 + \frac{16 r \kappa^2 k_d^2}{k_I}} - 1\right),

    k_2 = \frac{r k_I^2}{2k_d^4}\left(1 + \sqrt{1 + \frac{4k_d^3\,(k_I^2
          + 4\kappa k_d^3(1 + \kappa k_d^3))}{r k_I^3}}\right),

exactly as printed. Default constants from the nominal plant (docs/model.md,
"Gain conditions"):

- ``delta = 1 - I_min / I_max`` with ``I_max = I_h + M r^2`` and
  ``I_min = I_h + M r^2 - (m_a r l)^2 / (I_a + m_a l^2)``, the extreme values
  of the reduced inertia I(theta_a) (the appendix's mu_min/mu_max ratio);
- ``mu`` from the Corollary, ``1 + (m_a r l)^2 k_X / (2 sqrt(I_max (I_max J - (m_a r l)^2)))``
  with ``J = I_a + m_a l^2`` and ``k_X = 100 rad/s``;
- ``kappa = 1.5 / mu``, the middle of the Corollary's interval (1/mu, 2/mu);
- ``r`` the hoop radius.

All functions are pure and jittable (and differentiable in the gains).
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from hoopjax._pytree import is_concrete
from hoopjax._validate import describe, require_finite, require_positive
from hoopjax.plants.hoop import dynamics
from hoopjax.plants.hoop._params import PlantParams, validate_plant
from hoopjax.plants.hoop._pid import Gains

DEFAULT_KX = 100.0  #: rad/s, the Corollary's bound k_X on the actuator speed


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


def default_constants(
    nominal: PlantParams, *, kx=DEFAULT_KX, delta=None, mu=None, kappa=None, r=None
) -> Constants:
    """The constants derived from ``nominal``; any of them can be overridden.

    ``kappa`` defaults to 1.5/mu with the (possibly overridden) mu. Concrete values are
    checked as the command line checks them: a valid plant, ``kx``, ``mu``, ``kappa``, ``r``
    positive and finite, ``delta`` in [0, 1) (ValueError).
    """
    validate_plant(nominal, name="nominal", warn=False)
    for name, value in (("kx", kx), ("mu", mu), ("kappa", kappa), ("r", r)):
        if value is not None:
            require_positive(name, value)
    if delta is not None:
        values = require_finite("delta", delta)
        if values is not None and not np.all((values >= 0) & (values < 1)):
            raise ValueError(f"delta must be in [0, 1), got {describe(values)}")
    i_max = nominal.I_h + dynamics.total_mass(nominal) * nominal.r**2
    coupling_sq = dynamics.coupling(nominal) ** 2
    J = dynamics.actuator_inertia(nominal)
    i_min = i_max - coupling_sq / J
    if delta is None:
        delta = 1.0 - i_min / i_max
    if mu is None:
        mu = 1.0 + coupling_sq * kx / (2.0 * jnp.sqrt(i_max * (i_max * J - coupling_sq)))
    if kappa is None:
        kappa = 1.5 / mu
    if r is None:
        r = nominal.r
    return Constants(delta=jnp.asarray(delta), mu=jnp.asarray(mu), kappa=jnp.asarray(kappa), r=jnp.asarray(r))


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
