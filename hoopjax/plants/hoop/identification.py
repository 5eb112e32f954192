r"""What the hoop's logs can identify (:mod:`hoopjax.identify`): its parameters, the
combinations of them that its equations contain, and how a segment's initial state is guessed
from the measurements.

The equations of motion (:mod:`.dynamics`) contain the masses and inertias only through

.. math:: I_h, \quad M = m_h + m_a, \quad m_a l, \quad J = I_a + m_a l^2

(with ``r`` and ``g``; the rolling resistance, through ``M``). A log therefore determines these
four numbers and no more: of ``m_h, I_h, m_a, I_a, l`` one direction is invisible to any
experiment (docs/identification.md). :data:`COMBINATIONS` names them, so that the engine can
say which combination the data do determine when it finds a confounded set.
"""

from __future__ import annotations

import math

import jax.numpy as jnp

from hoopjax.plants.hoop._plant import PlantState

#: name -> (path in the closed loop, unit, the loop's value per unit, positive): the parameters
#: ``--params`` can name (besides a DC motor's). Positive ones are fitted in log coordinates;
#: the incline and the friction coefficients, which may be zero or negative (a fit may say so),
#: in their own.
PARAMETERS = {
    "m_h": ("plant.params.m_h", "kg", 1.0, True),
    "I_h": ("plant.params.I_h", "kg m^2", 1.0, True),
    "r": ("plant.params.r", "m", 1.0, True),
    "m_a": ("plant.params.m_a", "kg", 1.0, True),
    "I_a": ("plant.params.I_a", "kg m^2", 1.0, True),
    "l": ("plant.params.l", "m", 1.0, True),
    "beta_deg": ("plant.beta", "deg", math.pi / 180.0, False),
    "viscous": ("friction.viscous", "N m s/rad", 1.0, False),
    "coulomb": ("friction.coulomb", "N m", 1.0, False),
    "rolling": ("friction.rolling", "1", 1.0, False),
}

#: The noise an excitation design weights the channels by when the robot gives none (SI units:
#: a 4096-count encoder's order for o and theta_a, a MEMS gyro's for the rates).
DEFAULT_NOISE = {"o": 5e-4, "omega": 0.01, "theta_a": 1e-3, "omega_a": 0.02}

#: The combinations the equations contain: text -> (function of the SI values by name, unit).
COMBINATIONS = {
    "m_h + m_a": (lambda v: v["m_h"] + v["m_a"], "kg"),
    "m_a l": (lambda v: v["m_a"] * v["l"], "kg m"),
    "I_a + m_a l^2": (lambda v: v["I_a"] + v["m_a"] * v["l"] ** 2, "kg m^2"),
    "I_h": (lambda v: v["I_h"], "kg m^2"),
}


def values_of(plant) -> dict:
    """The SI values :data:`COMBINATIONS` read, from a :class:`~hoopjax.plants.hoop.Hoop`."""
    return {name: getattr(plant.params, name) for name in ("m_h", "I_h", "r", "m_a", "I_a", "l", "g")}


def guess_state(values: dict, rates: dict, plant) -> PlantState:
    """A segment's initial plant state from the measurements at its first row (``values``) and
    their time derivatives there (``rates``, by differences): a measured channel as it is, else
    ``omega = -do/dt / r`` and ``omega_a = d theta_a/dt``, else zero."""
    zero = jnp.zeros(())
    o = values.get("o", zero)
    theta_a = values.get("theta_a", zero)
    omega = values.get("omega", -rates["o"] / plant.params.r if "o" in rates else zero)
    omega_a = values.get("omega_a", rates.get("theta_a", zero))
    return PlantState(*(jnp.asarray(v) for v in (o, omega, theta_a, omega_a)))


def quantization_steps(counts: float, plant) -> dict:
    """The step of each channel an encoder of ``counts`` per revolution quantizes: the hoop
    angle's (as ``o = -r theta``, m) and the actuator angle's (rad)."""
    step = 2.0 * math.pi / counts
    return {"o": step * float(plant.params.r), "theta_a": step}
