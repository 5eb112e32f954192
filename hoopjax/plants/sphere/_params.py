"""The spherical robot's physical parameters (SI units)."""

from __future__ import annotations

import dataclasses

from hoopjax._pytree import pytree_dataclass

#: Every numeric parameter, in a fixed order.
PARAM_FIELDS = ("m_s", "I_s", "r", "m_a", "J_1", "J_2", "J_3", "l", "g")
#: The masses and inertias a model error scales (r, l and g stay exact, as for the hoop).
SCALED_FIELDS = ("m_s", "I_s", "m_a", "J_1", "J_2", "J_3")


@pytree_dataclass
class SphereParams:
    """A spherical shell (mass ``m_s``, isotropic inertia ``I_s`` about its centre, radius ``r``)
    and a pendulum on a spherical joint at the shell's centre (mass ``m_a``, centre of mass at
    distance ``l`` below the joint along its body axis 3, principal inertias ``J_1, J_2, J_3``
    about its centre of mass in its body frame); gravity ``g``.

    The defaults are the hoop's robot made spherical: the hoop's shell, its pendulum's mass, arm
    and inertia about the rolling axis (``J_2 = I_a``, and ``J_1 = J_2``), and a spin inertia
    ``J_3`` of a slender pendulum's order (docs/sphere.md). Every numeric field is a pytree leaf.
    """

    m_s: float = 1.0
    I_s: float = 0.021
    r: float = 0.18
    m_a: float = 3.28
    J_1: float = 0.035
    J_2: float = 0.035
    J_3: float = 0.02
    l: float = 0.14
    g: float = 9.81

    def replace(self, **changes) -> SphereParams:
        return dataclasses.replace(self, **changes)

    def scaled(self, scale) -> SphereParams:
        """Masses and inertias multiplied by ``scale`` (:data:`SCALED_FIELDS`; r, l and g exact)."""
        return self.replace(**{name: getattr(self, name) * scale for name in SCALED_FIELDS})
