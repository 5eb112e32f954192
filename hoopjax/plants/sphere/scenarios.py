"""The sphere's scenarios: go to a point, follow a straight line, follow a circle.

Each is a ready-made closed loop on an incline of slope ``beta`` rising along ``psi`` (neither
known to the controller), from rest with both attitudes the identity:

- ``go_to_point``: from 3 m away, ``(-3, 0)`` m, to the origin;
- ``straight_line``: ``p_ref = v t (cos 30 deg, sin 30 deg)`` at ``v = 0.2 m/s``, from 0.5 m beside it;
- ``circle``: radius 1 m once round in 40 s, ``p_ref = R (sin w t, 1 - cos w t)``, from its centre.

Defaults (:mod:`hoopjax.plants.sphere.defaults`): the nominal sphere as the true plant and as the
controller's model, the paper's gains (16, 7, 4), 10 deg rising along 30 deg, dt = 2.5 ms, 60 s.
:func:`paper_scenario` is the same with the command line's arguments (a robot file's model, the
hardware), and :func:`to_npz_dict` the arrays ``hoopjax simulate`` writes.
"""

from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp
import numpy as np

from hoopjax.core import (
    DEFAULT_OMEGA_A_LIMIT,
    ClosedLoop,
    Gains,
    Hardware,
    Reference,
    Trajectory,
    fixed_point,
    simulate,
    summarize_run,
)
from hoopjax.plants.sphere._params import PARAM_FIELDS, SphereParams, nominal_model
from hoopjax.plants.sphere._plant import Sphere
from hoopjax.plants.sphere.controllers import controller as make_controller
from hoopjax.plants.sphere.defaults import (
    ACTUATORS,
    CONTROLLERS,
    INCLINE_DEG,
    SCENARIO_DT,
    SCENARIO_PLANT_SCALE,
    SCENARIO_T,
    SCENARIOS,
    START_POSITION,
)
from hoopjax.plants.sphere.dynamics import SphereState

#: deg: the default incline and the direction along which it rises.
BETA_DEG, PSI_DEG = INCLINE_DEG["beta"], INCLINE_DEG["psi"]
#: s: the default horizon and step.
T, DT = SCENARIO_T, SCENARIO_DT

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
        return fixed_point(jnp.zeros(2)), START_POSITION
    if name == "straight_line":
        velocity = _LINE_SPEED * jnp.asarray([math.cos(_LINE_HEADING), math.sin(_LINE_HEADING)])
        beside = (0.5 * math.sin(_LINE_HEADING), -0.5 * math.cos(_LINE_HEADING))
        return Reference(params={"velocity": velocity}, position=_line, name=name), beside
    if name == "circle":
        params = {"radius": _RADIUS, "period": _PERIOD}
        return Reference(params=params, position=_circle, name=name), (0.0, _RADIUS)
    raise ValueError(f"scenario must be one of {', '.join(SCENARIOS)}, got {name!r}")


def reference_of(name: str) -> Reference:
    """The reference of scenario ``name`` (the one its closed loop and the tuner's rollouts track)."""
    return reference(name)[0]


def at_rest(position=(0.0, 0.0), dtype=None) -> SphereState:
    """The sphere at rest at ``position`` (m), both attitudes the identity (the pendulum hanging);
    ``dtype`` that of ``position`` if it is an array, else JAX's default float."""
    position = jnp.asarray(position, dtype if dtype is not None else jnp.result_type(float))
    identity = jnp.asarray([1.0, 0.0, 0.0, 0.0], position.dtype)
    zero = jnp.zeros(3, position.dtype)
    return SphereState(position, identity, identity, zero, zero)


def with_initial(x0: SphereState, values: dict) -> SphereState:
    """``x0`` with the named components (:data:`~hoopjax.plants.sphere.defaults.INITIAL_STATE`:
    ``x``, ``y``, ``q_s_0`` ... ``omega_a_3``) set; the quaternions are checked to be of unit
    length when the plant starts from it."""
    parts = {name: np.array(value, float) for name, value in x0._asdict().items()}
    for name, value in values.items():
        if name in ("x", "y"):
            parts["p"][("x", "y").index(name)] = value
        else:
            field, index = name.rsplit("_", 1)
            parts[field][int(index) - (0 if field.startswith("q") else 1)] = value
    return SphereState(**{name: jnp.asarray(value) for name, value in parts.items()})


@dataclasses.dataclass(frozen=True)
class SphereScenario:
    """A closed loop with its initial state, horizon and step (``nominal``: the controller's model)."""

    name: str
    system: ClosedLoop
    x0: SphereState
    T: float
    dt: float
    nominal: SphereParams | None = None

    @property
    def hardware(self) -> Hardware:
        return self.system.hardware

    @property
    def model(self) -> SphereParams:
        """The nominal model the controller was made for."""
        return self.nominal if self.nominal is not None else self.system.controller.nominal

    def run(self, dtype=None, omega_a_limit=DEFAULT_OMEGA_A_LIMIT, seed: int = 0, **kwargs) -> Trajectory:
        """:func:`hoopjax.core.simulate` of the scenario (keyword arguments passed on)."""
        return simulate(
            self.system, self.x0, T=self.T, dt=self.dt, dtype=dtype, omega_a_limit=omega_a_limit, seed=seed,
            **kwargs,
        )  # fmt: skip

    def describe(self) -> dict:
        """The resolved configuration (JSON-ready): plant, nominal model, gains, incline, times."""
        s = self.system
        law = s.controller.law or type(s.controller).__name__
        k = s.controller.gains if law == "pid" else None
        return {
            "plant": {name: float(getattr(s.plant.params, name)) for name in PARAM_FIELDS},
            "nominal": self.model.as_dict(),
            "actuator_preset": ACTUATORS[0],
            "controller": law,
            "gains": {"kp": float(k.kp), "kd": float(k.kd), "ki": float(k.ki)} if k is not None else None,
            "beta_deg": math.degrees(float(s.plant.beta)),
            "psi_deg": math.degrees(float(s.plant.psi)),
            "x0": {name: np.asarray(v, float).tolist() for name, v in self.x0._asdict().items()},
            "T": self.T,
            "dt": self.dt,
        }


def scenario(
    name: str = SCENARIOS[0],
    *,
    beta_deg: float = BETA_DEG,
    psi_deg: float = PSI_DEG,
    plant_scale: float = SCENARIO_PLANT_SCALE,
    plant_overrides: dict | None = None,
    nominal: SphereParams | None = None,
    controller: str = CONTROLLERS[0],
    gains: Gains | None = None,
    T: float = T,
    dt: float = DT,
    hardware: Hardware | None = None,
) -> SphereScenario:
    """Scenario ``name`` with the true plant's masses and inertias ``plant_scale`` x the
    controller's ``nominal`` model (default :class:`SphereParams`), then ``plant_overrides`` set
    (true values), and ``controller`` ``"pid"`` (``gains``, default the paper's) or ``"lqi"``
    (designed for ``nominal``; no gains); ``hardware`` (default: the ideal loop)."""
    nominal = nominal or SphereParams()
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got {controller!r}")
    if not (math.isfinite(plant_scale) and plant_scale > 0):
        raise ValueError(f"plant scale must be positive and finite, got {plant_scale!r}")
    for what, value in (("beta_deg", beta_deg), ("psi_deg", psi_deg)):
        if not math.isfinite(value):
            raise ValueError(f"{what} must be finite, got {value!r}")
    overrides = dict(plant_overrides or {})
    unknown = sorted(set(overrides) - set(PARAM_FIELDS))
    if unknown:
        raise ValueError(f"unknown sphere parameter {unknown[0]!r}; known: {', '.join(PARAM_FIELDS)}")
    ref, start = reference(name)
    true = nominal.scaled(plant_scale).replace(**overrides)
    plant = Sphere(params=true, beta=math.radians(beta_deg), psi=math.radians(psi_deg))
    plant.validate("plant")
    law = make_controller(controller, nominal, gains)
    system = ClosedLoop(plant=plant, controller=law, reference=ref).with_hardware(hardware or Hardware())
    return SphereScenario(name, system, at_rest(start), T, dt, nominal)


def paper_scenario(
    name: str = SCENARIOS[0],
    *,
    actuator: str | None = None,
    nominal_overrides: dict | None = None,
    **kwargs,
) -> SphereScenario:
    """:func:`scenario` with the controller's model a robot file's (``actuator``, its
    ``[plant]`` values ``nominal_overrides``): what the command line builds."""
    if kwargs.get("controller") == "lqi":
        kwargs["gains"] = None
    return scenario(name, nominal=nominal_model(actuator, nominal_overrides), **kwargs)


def summarize(trajectory: Trajectory, T: float) -> dict:
    """The figures of merit written to summary.json (plain floats; None if never settled). The
    settling band is the rollout's, ``max(2 % of |p_e(0)|, 1 mm)``."""
    p = np.asarray(trajectory.states.p)
    return summarize_run(trajectory.metrics, T, float(np.linalg.norm(p[0] - np.asarray(trajectory.o_ref)[0])))


def to_npz_dict(trajectory: Trajectory) -> dict:
    """The arrays ``hoopjax simulate --model sphere --out FILE.npz`` writes: ``t``; the shell
    centre ``x``, ``y`` (m) and the reference's ``x_ref``, ``y_ref``; ``q_s``, ``q_a`` (n x 4) and
    ``omega_s``, ``omega_a`` (n x 3, rad/s, plane frame); the applied ``tau`` (n x 3, N m) and the
    ``command``."""
    x = trajectory.states
    p, ref = np.asarray(x.p), np.broadcast_to(np.asarray(trajectory.o_ref), np.shape(x.p))
    out = {
        "t": trajectory.t,
        "x": p[:, 0],
        "y": p[:, 1],
        "q_s": x.q_s,
        "omega_s": x.omega_s,
        "q_a": x.q_a,
        "omega_a": x.omega_a,
        "x_ref": ref[:, 0],
        "y_ref": ref[:, 1],
        "tau": trajectory.tau,
        "command": trajectory.command,
        "current": trajectory.current,
        "power_in": trajectory.power_in,
    }
    return {key: np.asarray(jnp.asarray(value)) for key, value in out.items() if value is not None}
