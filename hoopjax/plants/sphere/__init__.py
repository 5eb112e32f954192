"""The spherical robot: a shell rolling on an incline of unknown slope and direction, driven by
an internal pendulum on a spherical joint (three motor torques). The planar hoop of
Madhushani, Maithripala and Berg is its reduction to one plane.

Its equations of motion (:mod:`.dynamics`, Newton-Euler with the forces eliminated) and an
independent derivation (:mod:`.lagrangian`, Lagrange-d'Alembert by autodiff) are here, with its
parameters (:class:`SphereParams`) and the plant the core simulates (:class:`Sphere`: three
torques, a planar output, unit quaternions kept by retraction) its regularized geometric PID
(:class:`SpherePID`) and an LQI baseline (:func:`lqi`); docs/sphere.md derives and checks them.
"""

from hoopjax.plants.sphere._lqi import SphereLQI, SphereLQIState, lqi
from hoopjax.plants.sphere._params import PARAM_FIELDS, SphereParams
from hoopjax.plants.sphere._pid import SpherePID, SpherePIDState
from hoopjax.plants.sphere._plant import Sphere
from hoopjax.plants.sphere.dynamics import SphereState

__all__ = [
    "PARAM_FIELDS",
    "Sphere",
    "SphereLQI",
    "SphereLQIState",
    "SpherePID",
    "SpherePIDState",
    "SphereParams",
    "SphereState",
    "lqi",
]  # fmt: skip
