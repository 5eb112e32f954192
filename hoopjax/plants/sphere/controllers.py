"""The sphere's controllers by name (:data:`hoopjax.plants.sphere.defaults.CONTROLLERS`): what a
command's ``--controller`` builds, in one place."""

from __future__ import annotations

from hoopjax.core import AbstractController, Gains
from hoopjax.plants.sphere._lqi import lqi
from hoopjax.plants.sphere._params import SphereParams
from hoopjax.plants.sphere._pid import SpherePID
from hoopjax.plants.sphere.defaults import CONTROLLERS


def controller(name: str, nominal: SphereParams, gains: Gains | None = None) -> AbstractController:
    """``"pid"``: the regularized geometric PID with ``gains`` (default: the paper's) on the
    ``nominal`` model; ``"lqi"``: the LQI designed for it (it has no gains: ``gains`` refused)."""
    if name not in CONTROLLERS:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got {name!r}")
    if name == "pid":
        return SpherePID(gains=gains or Gains(), nominal=nominal)
    if gains is not None:
        raise ValueError(f"gains set the PID's gains; the {name.upper()} controller has none")
    return lqi(nominal)
