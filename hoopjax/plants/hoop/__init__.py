"""The hoop robot (Madhushani, Maithripala and Berg): everything specific to it, in one folder.

Its parameters and equations of motion (paper, Section III; :mod:`.dynamics`, checked
against :mod:`.lagrangian`), friction, the plant the core simulates (:class:`Hoop`), its
controllers (the regularized geometric PID of Section IV and an LQI baseline), the
paper's gain conditions, scenarios, reproduction and animation; :mod:`.defaults` holds
every default without JAX.

The public names load on first use (PEP 562), so that reading :mod:`.defaults` starts no JAX.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "_api": ("StepInfo", "closed_loop", "make_step", "simulate", "step", "vector_field"),
    "_friction": ("Friction", "joint_friction_torque", "joint_speed", "rolling_resistance_torque"),
    "_lqi": ("DEFAULT_Q", "DEFAULT_R", "LQI", "LQIState", "linearization", "lqi", "solve_care"),
    "_params": (
        "ACTUATORS", "PARAM_FIELDS", "SCALED_FIELDS", "PlantParams", "PlantWarning", "cart", "max_incline",
        "pendulum", "preset", "validate_plant", "warn_if_no_equilibrium",
    ),
    "_pid": (
        "Controller", "ControlOutput", "Gains", "GeometricPID", "PIDState", "control", "pid_torque",
        "validate_gains",
    ),
    "_plant": ("PAPER_INITIAL_STATE", "Hoop", "PlantState", "State", "as_state"),
}  # fmt: skip
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}
_SUBMODULES = (
    "animation", "conditions", "defaults", "dynamics", "examples", "lagrangian", "reproduce", "scenarios",
)  # fmt: skip
#: The plant class the registry names ``hoop`` (loaded on first use, like every name here).
_ALIASES = {"PLANT": "Hoop"}

__all__ = sorted([*_WHERE, *_ALIASES])


def __getattr__(name: str):
    if name in _ALIASES:
        return __getattr__(_ALIASES[name])
    if name in _WHERE:
        value = getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
        globals()[name] = value
        return value
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *__all__, *_SUBMODULES])
