"""What the C exporter (:mod:`hoopjax.export`) needs to know of the hoop: the names and units of
what its controllers read and of their parameters, and how to read a tuning result."""

from __future__ import annotations

import math

from hoopjax.core import ControllerInterface, Signal
from hoopjax.plants.hoop.defaults import GAIN_UNITS, LQI_GAIN_UNITS, PARAMETER_UNITS

_MEANINGS = {
    "m_h": "hoop mass",
    "I_h": "hoop inertia about its centre",
    "r": "hoop radius",
    "m_a": "actuator mass",
    "I_a": "actuator inertia about its centre of mass",
    "l": "distance from the hoop centre to the actuator's centre of mass",
    "g": "gravitational acceleration",
}

_PARAMETERS = {
    "gains.kp": (GAIN_UNITS["kp"], "proportional gain k_p of eq. (PIDcontroller)"),
    "gains.kd": (GAIN_UNITS["kd"], "derivative gain k_d"),
    "gains.ki": (GAIN_UNITS["ki"], "integral gain k_I"),
    **{
        f"nominal.{name}": (unit, f"the controller's model: {_MEANINGS[name]}")
        for name, unit in PARAMETER_UNITS.items()
    },
    **{
        f"K[{i}]": (unit, f"LQI gain on {state}")
        for i, (unit, state) in enumerate(
            zip(LQI_GAIN_UNITS, ("o_e", "omega_e", "theta_a", "omega_a", "the integral xi"), strict=True)
        )
    },
    "r": (PARAMETER_UNITS["r"], "the controller's model: hoop radius"),
}

_MEASUREMENT = (
    Signal("o", "m", "hoop-centre position along the incline"),
    Signal("omega", "rad/s", "hoop angular velocity"),
    Signal("theta_a", "rad", "actuator angle, 0 straight below the hoop centre"),
    Signal("omega_a", "rad/s", "actuator angular velocity"),
)
_REFERENCE = (
    Signal("o_ref", "m", "reference position"),
    Signal("v_ref", "m/s", "reference velocity"),
    Signal("a_ref", "m/s^2", "reference acceleration"),
)
_TITLES = {
    "pid": "the hoop robot's regularized geometric PID (Madhushani, Maithripala and Berg)",
    "lqi": "the hoop robot's LQI (state feedback with integral action, designed by LQR)",
}


def interface(controller: str = "pid") -> ControllerInterface:
    """The hoop's C interface for ``controller`` (its prefix, measured values, reference and units)."""
    return ControllerInterface(
        prefix="hoop_controller",
        measurement=_MEASUREMENT,
        reference=_REFERENCE,
        parameters=_PARAMETERS,
        title=_TITLES[controller],
    )


def controller_from_report(report: dict, controller: str, nominal):
    """The controller a tuning result (``tune``'s gains.json, read as a dict) describes.

    PID: its ``kp``, ``kd``, ``ki`` with the nominal model ``nominal``; LQI: its ``K`` and ``r``.
    ValueError (one line) for a file of another model or controller, for a nominal model other
    than ``nominal`` (the gains were tuned for another robot), or for missing or bad values.
    """
    import numpy as np

    from hoopjax.plants.hoop._lqi import LQI
    from hoopjax.plants.hoop._params import PARAM_FIELDS
    from hoopjax.plants.hoop._pid import Gains, GeometricPID
    from hoopjax.plants.hoop.defaults import NAME

    if not isinstance(report, dict):
        raise ValueError("is not a tuning result (a JSON object with the gains)")
    problem = report.get("problem") if isinstance(report.get("problem"), dict) else {}
    model = report.get("model", problem.get("model", NAME))
    if model != NAME:
        raise ValueError(f"holds gains for the model {model!r}, not {NAME!r}")
    found = report.get("controller", "pid")
    if found != controller:
        raise ValueError(
            f"holds a {str(found).upper()} controller, not a {controller.upper()} (give --controller {found})"
        )
    tuned_for = problem.get("nominal")
    if isinstance(tuned_for, dict):
        for name in PARAM_FIELDS:
            if name not in tuned_for:
                continue
            value = _finite(tuned_for[name], f"problem.nominal.{name}")
            if not math.isclose(value, float(getattr(nominal, name)), rel_tol=1e-6):
                raise ValueError(
                    f"was tuned for a nominal model with {name} = {value:g}, but the "
                    f"controller's model here has {name} = {float(getattr(nominal, name)):g} (give the robot "
                    "file it was tuned with)"
                )

    def number(key):
        return _finite(report.get(key), key)

    if controller == "pid":
        gains = Gains(kp=number("kp"), kd=number("kd"), ki=number("ki"))
        return GeometricPID(gains=gains, nominal=nominal)
    K = report.get("K")
    if not isinstance(K, list) or len(K) != 5:
        raise ValueError(f"needs 'K', five finite LQI gains, got {str(K)[:60]}")
    return LQI(K=np.array([_finite(k, f"K[{i}]") for i, k in enumerate(K)]), r=number("r"))


def _finite(value, key: str) -> float:
    """A JSON number as a finite float (ValueError naming ``key`` otherwise)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"needs a finite number {key!r}, got {str(value)[:60]!r}")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise ValueError(f"needs a finite number {key!r}, got {str(value)[:60]}")
    return number
