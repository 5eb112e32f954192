r"""The parameters an identification estimates: where each lives in the closed loop, its unit,
and the coordinate the fit moves it in.

A plant's folder names its own (``identification.PARAMETERS``: its masses, its incline, its
friction); a DC motor adds its constants. A positive parameter is fitted in log coordinates,
``c = log(value)``, so that no step leaves the physical range and its interval,
``exp(c +- 1.96 sigma_c)``, stays positive; the others in their own unit.
"""

from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp

from hoopjax._pytree import get_at, set_at
from hoopjax.actuators import DCMotor

#: A DC motor's constants ``--params`` can name (hoopjax.actuators.MOTOR_FIELDS), with units.
MOTOR_PARAMETERS = {
    "resistance": "ohm",
    "torque_constant": "N m/A",
    "back_emf_constant": "V s/rad",
    "gear_ratio": "1",
    "efficiency": "1",
    "rotor_inertia": "kg m^2",
}


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One estimated parameter: ``name`` (as ``--params`` spells it), ``path`` (dotted, in the
    :class:`~hoopjax.core.ClosedLoop`), ``unit`` (of the value the user reads and writes),
    ``factor`` (the loop's value per unit: ``pi/180`` for an angle given in degrees) and
    ``positive`` (fitted in log coordinates)."""

    name: str
    path: str
    unit: str
    factor: float = 1.0
    positive: bool = True

    def value_in(self, system) -> float:
        """The parameter's value (its unit) in ``system``."""
        return float(get_at(system, self.path)) / self.factor

    def coordinate(self, value):
        return jnp.log(value) if self.positive else value

    def value(self, coordinate):
        return jnp.exp(coordinate) if self.positive else coordinate


def known_parameters(plant_package, system) -> dict:
    """Every parameter of ``system`` an identification can estimate, by name."""
    table = {
        name: Parameter(name, path, unit, factor, positive)
        for name, (path, unit, factor, positive) in plant_package.identification.PARAMETERS.items()
    }
    if isinstance(system.actuator, DCMotor):
        table.update(
            {name: Parameter(name, f"actuator.{name}", unit) for name, unit in MOTOR_PARAMETERS.items()}
        )
    return table


def resolve_parameters(plant_package, names, system) -> tuple[tuple[Parameter, ...], object]:
    """``(parameters, system)`` for the ``names`` asked: each known and given once (ValueError
    otherwise, naming the known ones); ``system`` gains the plant's zero friction when a
    friction coefficient is asked and it has none."""
    names = list(names)
    if not names:
        raise ValueError("--params needs at least one parameter name")
    known = known_parameters(plant_package, system)
    for name in names:
        if name not in known:
            if name in MOTOR_PARAMETERS:
                raise ValueError(
                    f"--params {name}: the robot has no DC motor (give a robot file's [motor] or --motor)"
                )
            raise ValueError(f"--params: unknown parameter {name!r}; known: {', '.join(known)}")
        if names.count(name) > 1:
            raise ValueError(f"--params: {name} is named twice")
    parameters = tuple(known[name] for name in names)
    if any(p.path.startswith("friction.") for p in parameters) and system.friction is None:
        system = dataclasses.replace(system, friction=plant_package.Friction())
    for p in parameters:
        value = p.value_in(system)
        if p.positive and not (math.isfinite(value) and value > 0):
            raise ValueError(f"{p.name} starts at {value:g}; a positive parameter needs a positive start")
    return parameters, system


def with_coordinates(system, parameters, coordinates):
    """``system`` with each parameter set from its coordinate (traceable)."""
    for i, p in enumerate(parameters):
        system = set_at(system, p.path, p.factor * p.value(coordinates[i]))
    return system
