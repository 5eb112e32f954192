r"""The hoop's constants of the paper's sufficient gain conditions (kICond) and (kpCond), Section II
(the bounds themselves, for any plant: :mod:`hoopjax.core.conditions`). Default constants from
the nominal plant (docs/model.md, "Gain conditions"):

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

import jax.numpy as jnp

from hoopjax.core.conditions import (
    DEFAULT_KX,
    Constants,
    check_overrides,
)
from hoopjax.core.conditions import Bounds as Bounds
from hoopjax.core.conditions import bounds as bounds
from hoopjax.core.conditions import k1_bound as k1_bound
from hoopjax.core.conditions import k2_bound as k2_bound
from hoopjax.core.conditions import ki_upper_bound as ki_upper_bound
from hoopjax.core.conditions import kp_lower_bounds as kp_lower_bounds
from hoopjax.plants.hoop import dynamics
from hoopjax.plants.hoop._params import PlantParams, validate_plant


def default_constants(
    nominal: PlantParams, *, kx=DEFAULT_KX, delta=None, mu=None, kappa=None, r=None
) -> Constants:
    """The constants derived from ``nominal``; any of them can be overridden.

    ``kappa`` defaults to 1.5/mu with the (possibly overridden) mu. Concrete values are
    checked as the command line checks them: a valid plant, ``kx``, ``mu``, ``kappa``, ``r``
    positive and finite, ``delta`` in [0, 1) (ValueError).
    """
    validate_plant(nominal, name="nominal", warn=False)
    check_overrides(kx=kx, delta=delta, mu=mu, kappa=kappa, r=r)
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
