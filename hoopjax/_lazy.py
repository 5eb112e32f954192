"""Public names that load on first use (PEP 562): a package's ``__getattr__`` and ``__dir__``.

Used where reading a package must not start JAX (the command line's ``--help``, the hoop's
JAX-free defaults).
"""

from __future__ import annotations

import importlib


def lazy_module(package: str, namespace: dict, exports: dict, submodules=(), aliases=None):
    """``(__getattr__, __dir__)`` for ``package``, whose globals are ``namespace``.

    ``exports`` maps a module (absolute) to the names it defines; ``submodules`` are loaded by
    name; ``aliases`` maps a public name to another public name.
    """
    where = {name: module for module, names in exports.items() for name in names}
    aliases = aliases or {}

    def __getattr__(name: str):
        if name in aliases:
            return __getattr__(aliases[name])
        if name in where:
            value = getattr(importlib.import_module(where[name]), name)
            namespace[name] = value  # later lookups skip this function
            return value
        if name in submodules:
            return importlib.import_module(f"{package}.{name}")
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__():
        return sorted([*namespace, *where, *aliases, *submodules])

    return __getattr__, __dir__
