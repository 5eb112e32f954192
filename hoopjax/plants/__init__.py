"""The plant registry: one folder per robot, named here by one line each (gymnax's registry).

A robot's folder ``hoopjax/plants/NAME/`` holds everything specific to it and imports
the core; its package exports ``PLANT``, a subclass of
:class:`hoopjax.core.AbstractPlant`, and ``defaults`` (JAX-free) and ``examples`` (its
components for the conformance suite, ``tests/test_conformance.py``) modules. The core
imports nothing of any folder (tested). (The command line, sweeps and tuning still speak the
hoop's parameters; a ``--model`` flag that picks a plant by its registry name is to come.)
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
