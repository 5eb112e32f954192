"""The spherical robot: a shell rolling on an incline of unknown slope and direction, driven by
an internal pendulum on a spherical joint (three motor torques). The planar hoop of
Madhushani, Maithripala and Berg is its reduction to one plane.

Its equations of motion (:mod:`.dynamics`, Newton-Euler with the forces eliminated) and an
independent derivation (:mod:`.lagrangian`, Lagrange-d'Alembert by autodiff) are here, with its
parameters (:class:`SphereParams`) and the plant the core simulates (:class:`Sphere`: three
torques, a planar output, unit quaternions kept by retraction), its regularized geometric PID
(:class:`SpherePID`) and an LQI baseline (:func:`lqi`), its gain conditions, sweeps'
distributions, scenarios, figures, animation and reproduction; :mod:`.defaults` holds every
default without JAX. docs/sphere.md derives and checks them.

The public names load on first use (PEP 562), so that reading :mod:`.defaults` starts no JAX.
"""

from __future__ import annotations

from hoopjax._lazy import lazy_module
from hoopjax.plants.sphere.defaults import NAME as NAME

_EXPORTS = {
    "hoopjax.core": ("Friction",),
    "hoopjax.plants.sphere._lqi": ("SphereLQI", "SphereLQIState", "lqi"),
    "hoopjax.plants.sphere._params": ("PARAM_FIELDS", "SCALED_FIELDS", "SphereParams", "nominal_model"),
    "hoopjax.plants.sphere._pid": ("SpherePID", "SpherePIDState"),
    "hoopjax.plants.sphere._plant": ("Noise", "Sphere"),
    "hoopjax.plants.sphere.dynamics": ("SphereState",),
    "hoopjax.plants.sphere.distributions": ("Box", "SphereSample", "box"),
}  # fmt: skip
_SUBMODULES = (
    "animation", "conditions", "controllers", "defaults", "distributions", "dynamics", "examples",
    "lagrangian", "plots", "reproduce", "scenarios",
)  # fmt: skip
#: ``PLANT``: the plant class the registry names ``sphere``.
_ALIASES = {"PLANT": "Sphere"}

__all__ = sorted(["NAME", *(name for names in _EXPORTS.values() for name in names), *_ALIASES])
__getattr__, __dir__ = lazy_module(__name__, globals(), _EXPORTS, _SUBMODULES, _ALIASES)
