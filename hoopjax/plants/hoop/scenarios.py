"""The paper's simulation scenarios (Section V) as ready-made closed loops.

Defaults: initial state (-2, -0.1, 0, 0.1, 0), gains (16, 7, 4), incline
20 deg, plant masses and inertias 1.5 x nominal (the paper's "50% different";
r and l exact), 30 s. The controller always uses the actuator preset's
nominal parameters.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from hoopjax.core import (
    DEFAULT_OMEGA_A_LIMIT,
    SCENARIO_REFERENCES,
    ClosedLoop,
    Hardware,
    Trajectory,
    summarize_run,
)
from hoopjax.plants.hoop._api import closed_loop, simulate
from hoopjax.plants.hoop._params import PARAM_FIELDS, PlantParams, nominal_model
from hoopjax.plants.hoop._pid import Gains
from hoopjax.plants.hoop._plant import PAPER_INITIAL_STATE, State
from hoopjax.plants.hoop.controllers import controller as make_controller
from hoopjax.plants.hoop.defaults import PAPER_BETA_DEG, PAPER_DT, PAPER_PLANT_SCALE, PAPER_T

SCENARIOS = tuple(SCENARIO_REFERENCES)


def reference_of(name: str):
    """The reference of scenario ``name`` (the one its closed loop and the tuner's rollouts track)."""
    if name not in SCENARIOS:
        raise ValueError(f"scenario must be one of {', '.join(SCENARIOS)}, got {name!r}")
    return SCENARIO_REFERENCES[name]()


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A closed loop plus its initial state and horizon."""

    name: str
    system: ClosedLoop
    x0: State
    T: float
    dt: float
    nominal: PlantParams | None = None  #: the controller's model (None: the PID's own)

    @property
    def hardware(self) -> Hardware:
        return self.system.hardware

    @property
    def model(self) -> PlantParams:
        """The nominal model the controller was made for."""
        return self.nominal if self.nominal is not None else self.system.controller.nominal

    def run(self, dtype=None, omega_a_limit=DEFAULT_OMEGA_A_LIMIT, seed: int = 0) -> Trajectory:
        return simulate(
            self.system, x0=self.x0, T=self.T, dt=self.dt, dtype=dtype, omega_a_limit=omega_a_limit, seed=seed
        )

    def describe(self) -> dict:
        """The resolved configuration (JSON-ready): plant, nominal model, gains, incline, times."""
        s = self.system
        law = s.controller.law or type(s.controller).__name__
        pid = law == "pid"
        k = s.controller.gains if pid else None
        return {
            "plant": {name: float(getattr(s.plant.params, name)) for name in PARAM_FIELDS},
            "nominal": {name: float(getattr(self.model, name)) for name in PARAM_FIELDS},
            "actuator_preset": s.plant.params.actuator,
            "controller": law,
            "gains": {"kp": float(k.kp), "kd": float(k.kd), "ki": float(k.ki)} if pid else None,
            "beta_deg": math.degrees(float(s.plant.beta)),
            "x0": [float(v) for v in self.x0],
            "T": self.T,
            "dt": self.dt,
        }


def paper_scenario(
    name: str = "fixed_point",
    *,
    beta_deg: float = PAPER_BETA_DEG,
    plant_overrides: dict | None = None,
    plant_scale: float = PAPER_PLANT_SCALE,
    actuator: str = "pendulum",
    gains: Gains | None = None,
    T: float = PAPER_T,
    dt: float = PAPER_DT,
    x0: State = PAPER_INITIAL_STATE,
    nominal_overrides: dict | None = None,
    hardware: Hardware | None = None,
    controller: str = "pid",
) -> Scenario:
    """One of the paper's scenarios, with any of its settings changed.

    The controller's model is the preset with ``nominal_overrides`` (a robot
    file's [plant] values); the true plant is that model with its masses and
    inertias multiplied by ``plant_scale``, then ``plant_overrides`` set (true values).
    ``hardware``: actuator, sensors, friction, timing (default: the paper's ideal loop).
    ``controller``: ``"pid"`` (the paper's, with ``gains``) or ``"lqi"`` (designed for the same
    nominal model).
    """
    if name not in SCENARIO_REFERENCES:
        raise ValueError(f"scenario must be one of {', '.join(SCENARIOS)}, got {name!r}")
    overrides = dict(plant_overrides or {})
    unknown = sorted((set(overrides) | set(nominal_overrides or {})) - set(PARAM_FIELDS))
    if unknown:
        raise ValueError(f"unknown plant parameter {unknown[0]!r}; known: {', '.join(PARAM_FIELDS)}")
    if not math.isfinite(plant_scale) or plant_scale <= 0:
        raise ValueError(f"plant scale must be positive and finite, got {plant_scale:g}")
    nominal = nominal_model(actuator, nominal_overrides)
    plant = nominal.scaled(plant_scale).replace(**overrides)  # given values are the true ones
    law = make_controller(controller, nominal, gains if controller == "pid" else None)
    system = closed_loop(
        plant,
        law,
        SCENARIO_REFERENCES[name](),
        math.radians(beta_deg),
        hardware or Hardware(),
    )
    return Scenario(name=name, system=system, x0=x0, T=T, dt=dt, nominal=nominal)


def at_rest() -> State:
    """The hoop at rest at o = 0, the pendulum hanging, no integral (a replay's start)."""
    return State(*(0.0,) * len(State._fields))


def with_initial(x0: State, values: dict) -> State:
    """``x0`` with the named components (:data:`~hoopjax.plants.hoop.defaults.INITIAL_STATE`) set."""
    return x0._replace(**values)


def omega_error(scenario: Scenario, trajectory: Trajectory):
    """omega_e(t) = omega - omega_ref with omega_ref = -o_ref_dot / r_nominal."""
    _, o_ref_dot, _ = jax.vmap(scenario.system.reference.derivatives)(trajectory.t)
    return trajectory.states.omega + o_ref_dot / scenario.model.r


def summarize(trajectory: Trajectory, T: float, fixed_point: bool = True) -> dict:
    """The figures of merit written to summary.json (plain floats; None if never settled).

    The peak (overshoot) means something only for a set point: it is left out for a moving
    reference (``fixed_point=False``). The settling band is that of :func:`rollout`,
    ``max(2 % of |o_e(0)|, 1 mm)``.
    """
    initial_error = abs(float(trajectory.states.o[0]) - float(trajectory.o_ref[0]))
    row = summarize_run(trajectory.metrics, T, initial_error)
    if fixed_point:
        m = trajectory.metrics
        row.update(peak_position=float(m.peak_position), peak_time=float(m.peak_time))
    return row


def to_npz_dict(trajectory: Trajectory) -> dict:
    """The 1-D arrays written by ``hoopjax simulate --out FILE.npz``."""
    out = {"t": trajectory.t}
    out.update(trajectory.states._asdict())
    out.update(
        o_ref=trajectory.o_ref,
        tau=trajectory.tau,
        tau_u=trajectory.tau_u,
        command=trajectory.command,
        current=trajectory.current,
        power_in=trajectory.power_in,
    )
    return {key: np.asarray(jnp.asarray(value)) for key, value in out.items() if value is not None}
