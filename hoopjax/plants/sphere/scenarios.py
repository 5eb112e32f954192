"""The sphere's scenarios: go to a point, follow a straight line, follow a circle.

Each is a ready-made closed loop on an incline of slope ``beta`` rising along ``psi`` (neither
known to the controller), from rest with both attitudes the identity:

- ``go_to_point``: from 3 m away, ``(-3, 0)`` m, to the origin;
- ``straight_line``: ``p_ref = v t (cos 30 deg, sin 30 deg)`` at ``v = 0.2 m/s``, from 0.5 m beside it;
- ``circle``: radius 1 m once round in 40 s, ``p_ref = R (sin w t, 1 - cos w t)``, from its centre.

Defaults: the nominal sphere as the true plant and as the controller's model, the paper's gains
(16, 7, 4), 10 deg rising along 30 deg, dt = 2.5 ms, 60 s.
"""

from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp

from hoopjax.core import ClosedLoop, Gains, Reference, Trajectory, fixed_point, simulate
from hoopjax.plants.sphere._lqi import lqi
from hoopjax.plants.sphere._params import SphereParams
from hoopjax.plants.sphere._pid import SpherePID
from hoopjax.plants.sphere._plant import Sphere
from hoopjax.plants.sphere.dynamics import SphereState

#: The scenarios' names, the first the default.
SCENARIOS = ("go_to_point", "straight_line", "circle")
#: The controllers a scenario can run.
CONTROLLERS = ("pid", "lqi")
#: deg: the default incline and the direction along which it rises.
BETA_DEG, PSI_DEG = 10.0, 30.0
#: s: the default horizon and step.
T, DT = 60.0, 2.5e-3

_LINE_SPEED, _LINE_HEADING = 0.2, math.radians(30.0)
_RADIUS, _PERIOD = 1.0, 40.0


def _line(t, params):
    return params["velocity"] * t


def _circle(t, params):
    w = 2 * math.pi / params["period"]
    return params["radius"] * jnp.stack([jnp.sin(w * t), 1.0 - jnp.cos(w * t)])


def reference(name: str) -> tuple[Reference, tuple[float, float]]:
    """(the reference, the start position in m) of scenario ``name``."""
    if name == "go_to_point":
        return fixed_point(jnp.zeros(2)), (-3.0, 0.0)
    if name == "straight_line":
        velocity = _LINE_SPEED * jnp.asarray([math.cos(_LINE_HEADING), math.sin(_LINE_HEADING)])
        beside = (0.5 * math.sin(_LINE_HEADING), -0.5 * math.cos(_LINE_HEADING))
        return Reference(params={"velocity": velocity}, position=_line, name=name), beside
    if name == "circle":
        params = {"radius": _RADIUS, "period": _PERIOD}
        return Reference(params=params, position=_circle, name=name), (0.0, _RADIUS)
    raise ValueError(f"scenario must be one of {', '.join(SCENARIOS)}, got {name!r}")


@dataclasses.dataclass(frozen=True)
class SphereScenario:
    """A closed loop with its initial state, horizon and step."""

    name: str
    system: ClosedLoop
    x0: SphereState
    T: float
    dt: float

    def run(self, dtype=None, **kwargs) -> Trajectory:
        """:func:`hoopjax.core.simulate` of the scenario (keyword arguments passed on)."""
        return simulate(self.system, self.x0, T=self.T, dt=self.dt, dtype=dtype, **kwargs)


def scenario(
    name: str = SCENARIOS[0],
    *,
    beta_deg: float = BETA_DEG,
    psi_deg: float = PSI_DEG,
    plant_scale: float = 1.0,
    nominal: SphereParams | None = None,
    controller: str = CONTROLLERS[0],
    gains: Gains | None = None,
    T: float = T,
    dt: float = DT,
) -> SphereScenario:
    """Scenario ``name`` with the true plant's masses and inertias ``plant_scale`` x the
    controller's ``nominal`` model (default :class:`SphereParams`), and ``controller`` ``"pid"``
    (``gains``, default the paper's) or ``"lqi"`` (designed for ``nominal``; no gains)."""
    nominal = nominal or SphereParams()
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got {controller!r}")
    if controller == "lqi" and gains is not None:
        raise ValueError("gains set the PID's gains; the LQI controller has none")
    if not (math.isfinite(plant_scale) and plant_scale > 0):
        raise ValueError(f"plant_scale must be positive, got {plant_scale!r}")
    ref, start = reference(name)
    plant = Sphere(params=nominal.scaled(plant_scale), beta=math.radians(beta_deg), psi=math.radians(psi_deg))
    plant.validate("plant")
    law = SpherePID(gains=gains or Gains(), nominal=nominal) if controller == "pid" else lqi(nominal)
    identity = jnp.asarray([1.0, 0.0, 0.0, 0.0])
    x0 = SphereState(jnp.asarray(start), identity, identity, jnp.zeros(3), jnp.zeros(3))
    return SphereScenario(name, ClosedLoop(plant=plant, controller=law, reference=ref), x0, T, dt)
