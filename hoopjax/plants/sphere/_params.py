"""The spherical robot's physical parameters (SI units)."""

from __future__ import annotations

import dataclasses
from typing import ClassVar

from hoopjax._pytree import pytree_dataclass
from hoopjax.plants.sphere.defaults import ACTUATORS, PARAMETER_UNITS
from hoopjax.plants.sphere.defaults import SCALED_FIELDS as SCALED_FIELDS

#: Every numeric parameter, in a fixed order (the defaults' units table's).
PARAM_FIELDS = tuple(PARAMETER_UNITS)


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

    #: The actuator preset (the sphere has one: a pendulum), as the hoop's parameters name theirs.
    actuator: ClassVar[str] = ACTUATORS[0]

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

    def as_dict(self) -> dict:
        """Every parameter as a float (JSON-ready)."""
        return {name: float(getattr(self, name)) for name in PARAM_FIELDS}

    def second_moments(self) -> tuple:
        """The pendulum's second moments ``S_i = int x_i^2 dm`` about its centre of mass along its
        body axes (kg m^2): ``S_1 = (J_2 + J_3 - J_1) / 2`` and cyclically; all non-negative
        exactly when ``J_1, J_2, J_3`` satisfy the triangle inequality."""
        J_1, J_2, J_3 = self.J_1, self.J_2, self.J_3
        return (J_2 + J_3 - J_1) / 2, (J_1 + J_3 - J_2) / 2, (J_1 + J_2 - J_3) / 2

    def with_second_moments(self, S_1, S_2, S_3) -> SphereParams:
        """The parameters with the pendulum's principal inertias those of second moments ``S``:
        ``J_1 = S_2 + S_3``, ``J_2 = S_1 + S_3``, ``J_3 = S_1 + S_2``."""
        return self.replace(J_1=S_2 + S_3, J_2=S_1 + S_3, J_3=S_1 + S_2)

    def scaled(self, scale) -> SphereParams:
        """Masses and inertias multiplied by ``scale`` (:data:`SCALED_FIELDS`; r, l and g exact)."""
        return self.replace(**{name: getattr(self, name) * scale for name in SCALED_FIELDS})


def nominal_model(actuator: str | None = None, overrides: dict | None = None) -> SphereParams:
    """The controller's model a robot file describes: the nominal sphere with its ``[plant]``
    values (``actuator``: its one preset, ``"pendulum"``, or None)."""
    if actuator not in (None, *ACTUATORS):
        raise ValueError(f"the sphere's actuator is one of {', '.join(ACTUATORS)}, got {actuator!r}")
    unknown = sorted(set(overrides or {}) - set(PARAM_FIELDS))
    if unknown:
        raise ValueError(f"unknown sphere parameter {unknown[0]!r}; known: {', '.join(PARAM_FIELDS)}")
    return SphereParams().replace(**(overrides or {}))
