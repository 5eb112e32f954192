"""Plant parameters of the hoop robot and the actuator presets of the paper.

Section III of the paper: a hoop of mass ``m_h``, central inertia ``I_h`` and
radius ``r`` rolls without slip; an actuator of mass ``m_a`` and central inertia
``I_a`` keeps its centre of mass at the constant distance ``l`` from the hoop
centre (the constant-distance assumption). ``g`` is the gravitational
acceleration. The nominal values are those of Section V (Simulation Results).
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np

from hoopjax._pytree import is_concrete, pytree_dataclass, static_field
from hoopjax._validate import describe, require_positive
from hoopjax.core._plant import PlantWarning as PlantWarning
from hoopjax.plants.hoop.defaults import ACTUATORS, PARAMETER_UNITS
from hoopjax.plants.hoop.defaults import SCALED_FIELDS as SCALED_FIELDS

#: All numeric plant parameters, in a fixed order (the defaults' units table's).
PARAM_FIELDS = tuple(PARAMETER_UNITS)


@pytree_dataclass
class PlantParams:
    """Physical parameters of the hoop robot (SI units).

    Every numeric field is a pytree leaf, so a batch of plants is a
    ``PlantParams`` whose leaves are arrays (vmap with ``in_axes=0``).
    ``actuator`` is static: ``"pendulum"`` (a pendulum driven about the hoop
    centre, tau_fc = 0) or ``"cart"`` (a cart running on a circle inside the
    hoop, tau_c = 0). Both obey the same equations of motion; they differ in
    the admissible geometry (a cart's centre of mass must stay inside the hoop,
    l < r).
    """

    m_h: float = 1.0
    I_h: float = 0.021
    r: float = 0.18
    m_a: float = 3.28
    I_a: float = 0.035
    l: float = 0.14
    g: float = 9.81
    actuator: str = static_field(default="pendulum")

    def replace(self, **changes) -> PlantParams:
        return dataclasses.replace(self, **changes)

    def scaled(self, scale) -> PlantParams:
        """Masses and inertias multiplied by ``scale`` (the paper's model error).

        r, l and g stay exact: the paper's "50% different" plant is
        ``nominal.scaled(1.5)`` (see docs/model.md).
        """
        return self.replace(**{name: getattr(self, name) * scale for name in SCALED_FIELDS})

    def as_dict(self) -> dict:
        return {name: getattr(self, name) for name in PARAM_FIELDS}


def pendulum() -> PlantParams:
    """The paper's nominal robot with a pendulum actuator (Section V values)."""
    return PlantParams(actuator="pendulum")


def cart() -> PlantParams:
    """The paper's nominal robot with an internal-cart actuator (Section V values)."""
    return PlantParams(actuator="cart")


def preset(actuator: str) -> PlantParams:
    if actuator not in ACTUATORS:
        raise ValueError(f"actuator must be one of {', '.join(ACTUATORS)}, got {actuator!r}")
    return pendulum() if actuator == "pendulum" else cart()


def nominal_model(actuator: str | None = None, overrides: dict | None = None) -> PlantParams:
    """The controller's model a robot file describes: the ``actuator`` preset (default the
    first) with its ``[plant]`` values."""
    return preset(ACTUATORS[0] if actuator is None else actuator).replace(**(overrides or {}))


def validate_plant(plant: PlantParams, *, name: str = "plant", warn: bool = True) -> None:
    """Raise ValueError for a physically impossible plant; warn outside the paper's assumptions.

    Works on scalar or batched leaves (every element is checked); skipped for
    traced values, which cannot be inspected.
    """
    if not isinstance(plant, PlantParams):
        raise ValueError(f"{name} must be hoopjax.PlantParams, got {type(plant).__name__}")
    if not is_concrete(plant):
        return
    if plant.actuator not in ACTUATORS:
        raise ValueError(f"{name}: actuator must be one of {', '.join(ACTUATORS)}, got {plant.actuator!r}")
    values = {field: require_positive(f"{name}: {field}", getattr(plant, field)) for field in PARAM_FIELDS}
    if plant.actuator == "cart" and not np.all(values["l"] < values["r"]):
        raise ValueError(
            f"{name}: a cart's centre of mass runs inside the hoop, so l < r is required "
            f"(l = {describe(values['l'])}, r = {describe(values['r'])})"
        )
    if not warn:
        return
    r, m_a, I_a, l = (values[k] for k in ("r", "m_a", "I_a", "l"))
    if np.any(I_a + m_a * l**2 <= m_a * r * l):
        warnings.warn(
            f"{name}: I_a + m_a l^2 <= m_a r l, so the motor torque's effect on the hoop "
            "changes sign at some actuator angle (the input map passes through zero)",
            PlantWarning,
            stacklevel=2,
        )


def warn_if_no_equilibrium(plant: PlantParams, beta, *, name: str = "plant") -> None:
    """Warn when m_a l / ((m_h + m_a) r) < |sin beta|: no actuator equilibrium exists.

    At rest the gravity moments about the contact point balance only if
    sin(theta_a + beta) = M r sin(beta) / (m_a l) has a solution (docs/model.md).
    """
    if not is_concrete((plant, beta)):
        return
    ratio = (
        np.asarray(plant.m_a)
        * np.asarray(plant.l)
        / ((np.asarray(plant.m_h) + np.asarray(plant.m_a)) * np.asarray(plant.r))
    )
    if np.any(ratio < np.abs(np.sin(np.asarray(beta, dtype=float)))):
        warnings.warn(
            f"{name}: m_a l/((m_h+m_a) r) = {describe(ratio)} < |sin beta|: the actuator has no "
            "equilibrium on this incline, so the hoop cannot be held still",
            PlantWarning,
            stacklevel=2,
        )


def max_incline(plant: PlantParams) -> float:
    """Largest |beta| (rad) at which an actuator equilibrium exists (paper: 36 deg nominal)."""
    ratio = plant.m_a * plant.l / ((plant.m_h + plant.m_a) * plant.r)
    return math.asin(min(1.0, float(ratio)))
