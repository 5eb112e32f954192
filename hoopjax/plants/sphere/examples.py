"""The sphere's example components: what the conformance suite runs for this plant.

It takes every core actuator (torque sources, and geared DC motors: one per axis, their rotors in
its equations); its sensors measure velocities (gyros: its attitude's rates are not its angles'
derivatives, so it takes no velocity estimator).
"""

from __future__ import annotations

import math

import jax.numpy as jnp

from hoopjax.core import Friction, Gains, fixed_point
from hoopjax.plants.sphere._lqi import lqi
from hoopjax.plants.sphere._params import SphereParams
from hoopjax.plants.sphere._pid import SpherePID
from hoopjax.plants.sphere._plant import Noise, Sphere
from hoopjax.plants.sphere.scenarios import at_rest
from hoopjax.sensors import Sensors


def conformance() -> dict:
    """Example components of the sphere (float leaves throughout, so every leaf differentiates)."""
    nominal = SphereParams()
    return {
        "plant": Sphere(params=nominal.scaled(1.2), beta=math.radians(10.0), psi=math.radians(30.0)),
        "controllers": {"pid": SpherePID(Gains(16.0, 7.0, 4.0), nominal), "lqi": lqi(nominal)},
        "x0": at_rest((-1.0, 0.5)),
        "reference": fixed_point(jnp.zeros(2)),
        "friction": Friction(viscous=0.01, coulomb=0.05, rolling=0.005),
        "sensors": Sensors(noise=Noise(p=5e-4, attitude=0.002, omega_a=0.01), encoder_counts=4096.0),
        "batch": {"plant.psi": [0.0, math.radians(90.0), math.radians(200.0)]},
    }
