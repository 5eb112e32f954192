"""The plant registry: one folder per robot, named here by one line each (gymnax's registry).

A robot's folder ``hoopjax/plants/NAME/`` holds everything specific to it and imports
the core. Its package exports ``NAME`` (its registry name), ``PLANT`` (a subclass of
:class:`hoopjax.core.AbstractPlant`) and these modules:

- ``defaults``: every default, without JAX (the command line's ``--help`` reads it);
- ``examples``: its components for the conformance suite (``tests/test_conformance.py``);
- ``scenarios`` (``SCENARIOS``, ``paper_scenario``, ``to_npz_dict``), ``plots``,
  ``animation`` and ``reproduce``: what ``simulate``, ``plot``, ``animate`` and
  ``reproduce`` call for the plant that ``--model NAME`` (or a robot file's ``model``) names;
- ``export``: ``interface(controller)`` (a :class:`hoopjax.core.ControllerInterface`: the C
  names and units) and ``controller_from_report`` (a tuning result's controller), for ``export``.

The core imports nothing of any folder (tested). (The sweeps' box, the robot file's tables
and the tuner still speak the hoop's parameters.)
"""

from __future__ import annotations

import importlib

#: name -> the package of its folder.
REGISTRY = {
    "hoop": "hoopjax.plants.hoop",
}

#: The plant every command uses.
DEFAULT_PLANT = "hoop"


def names() -> tuple[str, ...]:
    """The registered plants' names."""
    return tuple(REGISTRY)


def load(name: str):
    """The package of plant ``name`` (ValueError naming the known ones otherwise)."""
    if name not in REGISTRY:
        raise ValueError(f"unknown model {name!r}; known: {', '.join(REGISTRY)}")
    return importlib.import_module(REGISTRY[name])
