"""The hoop's distributions of plants, inclines and initial states for Monte-Carlo sweeps.

A distribution maps a rollout's global index to its sample, deterministically:
:class:`Box` folds the index into the seed key (so a rollout's sample does not
depend on chunking, device count or process count), :class:`Grid` unravels it
over a Cartesian product. Both are static (hashable) configuration; ``draw``
is pure and vmaps over indices. They implement the core's
:class:`~hoopjax.core.AbstractDistribution` through :class:`HoopDistribution`, which a
user's own distribution of hoop samples subclasses too.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hoopjax._pytree import cast_floats
from hoopjax.core import AbstractBox, AbstractDistribution, Case
from hoopjax.core._distribution import check_range
from hoopjax.plants.hoop._params import PARAM_FIELDS, SCALED_FIELDS, PlantParams, pendulum
from hoopjax.plants.hoop._pid import Controller, Gains
from hoopjax.plants.hoop._plant import PAPER_INITIAL_STATE, Hoop, State
from hoopjax.plants.hoop.controllers import controller
from hoopjax.plants.hoop.defaults import BOX_STANDARD_ERRORS, NAME, SCENARIOS, SWEEP_BETA_DEG, SWEEP_SPREAD

STATE_FIELDS = State._fields
#: The plant parameters a reported point gives (g is never uncertain).
REPORTED_FIELDS = tuple(name for name in PARAM_FIELDS if name != "g")


class Sample(NamedTuple):
    """One rollout's true plant, incline (rad) and initial state (batched under vmap)."""

    plant: PlantParams
    beta: jnp.ndarray
    x0: State


class HoopDistribution(AbstractDistribution):
    """A distribution of hoop :class:`Sample` s: what the sweep and the tuner ask of it.

    Subclasses implement :meth:`draw` and have a ``nominal`` :class:`PlantParams` and an
    ``x0`` :class:`State`.
    """

    model = NAME

    def case(self, sample: Sample) -> Case:
        """The hoop on its incline, and the initial state."""
        return Case(plant=Hoop(params=sample.plant, beta=sample.beta), x0=sample.x0)

    def nominal_case(self) -> Case:
        """The nominal hoop on level ground from ``x0``."""
        return Case(plant=Hoop(params=self.nominal, beta=0.0), x0=self.x0)

    def columns(self, sample: Sample) -> dict:
        """Every plant parameter, ``beta`` (rad) and ``x0_<component>``."""
        out = {name: np.asarray(getattr(sample.plant, name)) for name in PARAM_FIELDS}
        out["beta"] = np.asarray(sample.beta)
        out.update({f"x0_{name}": np.asarray(getattr(sample.x0, name)) for name in STATE_FIELDS})
        return out

    def nominal_controller(self, gains: Gains | None = None) -> Controller:
        """The geometric PID with ``gains`` (default: the paper's) on the nominal model."""
        return controller("pid", self.nominal, gains)


def _pairs(mapping: Mapping | None, allowed: Sequence[str], what: str) -> tuple:
    items = tuple(sorted((mapping or {}).items()))
    for name, _ in items:
        if name not in allowed:
            raise ValueError(f"unknown {what} {name!r}; known: {', '.join(allowed)}")
    return items


@dataclasses.dataclass(frozen=True)
class Box(HoopDistribution, AbstractBox):
    """Independent uniform draws (the project's default "box").

    ``factors``: name -> (low, high) multiplying the nominal value of a plant
    parameter; parameters not listed stay exact. ``beta``: (low, high) in rad.
    ``x0_ranges``: state component -> (low, high), absolute; components not
    listed take their value from ``x0``.
    """

    nominal: PlantParams = pendulum()
    factors: tuple = tuple((name, (1 - SWEEP_SPREAD, 1 + SWEEP_SPREAD)) for name in SCALED_FIELDS)
    beta: tuple = (-math.radians(SWEEP_BETA_DEG), math.radians(SWEEP_BETA_DEG))
    x0: State = PAPER_INITIAL_STATE
    x0_ranges: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "factors", _pairs(dict(self.factors), PARAM_FIELDS, "plant parameter"))
        object.__setattr__(self, "x0_ranges", _pairs(dict(self.x0_ranges), STATE_FIELDS, "state component"))
        for name, bounds in self.factors:
            check_range(name, bounds, positive=True)
        for name, bounds in self.x0_ranges:
            check_range(name, bounds)
        lo, hi = check_range("beta", self.beta)
        if max(abs(lo), abs(hi)) >= math.pi / 2:
            raise ValueError(f"|beta| must be below 90 degrees, got range ({lo:g}, {hi:g}) rad")
        object.__setattr__(self, "x0", State(*(float(v) for v in self.x0)))

    size = None  #: unbounded: any number of draws

    @property
    def varies_initial_state(self) -> bool:
        return bool(self.x0_ranges)

    def report(self, sample: Sample) -> dict:
        """Every plant parameter but ``g`` (never uncertain) and the incline ``beta_deg``."""
        return {"plant": {name: float(getattr(sample.plant, name)) for name in REPORTED_FIELDS},
                "beta_deg": math.degrees(float(sample.beta))}  # fmt: skip

    @property
    def coordinates(self) -> tuple:
        """The cube's coordinates: each factor (a multiple of the nominal value), then beta (rad),
        then each ``x0_ranges`` component."""
        return (*self.factors, ("beta", tuple(self.beta)), *(("x0_" + k, r) for k, r in self.x0_ranges))

    def at(self, z, dtype=jnp.float32) -> Sample:
        """The sample at unit-cube coordinates ``z`` (:attr:`coordinates` in order; 0 is each
        range's low end, 1 its high end); components of the initial state without a range are
        ``x0``'s. Differentiable in ``z``; :meth:`draw` is distributed as ``at`` of a uniform point."""
        z = jnp.asarray(z, dtype)
        n = len(self.factors)
        changes = {name: jnp.asarray(getattr(self.nominal, name), dtype) * (lo + (hi - lo) * z[i])
                   for i, (name, (lo, hi)) in enumerate(self.factors)}  # fmt: skip
        lo, hi = self.beta
        beta = lo + (hi - lo) * z[n]
        ranges = {name: n + 1 + i for i, (name, _) in enumerate(self.x0_ranges)}
        bounds = dict(self.x0_ranges)
        x0 = State(
            *(
                bounds[name][0] + (bounds[name][1] - bounds[name][0]) * z[ranges[name]]
                if name in ranges
                else jnp.asarray(getattr(self.x0, name), dtype)
                for name in STATE_FIELDS
            )
        )
        plant = cast_floats(self.nominal, dtype).replace(**changes)
        return Sample(plant=plant, beta=beta, x0=x0)

    def draw(self, key, index, dtype=jnp.float32) -> Sample:
        keys = jax.random.split(jax.random.fold_in(key, index), len(PARAM_FIELDS) + 1 + len(STATE_FIELDS))
        uniform = lambda k, lo, hi: jax.random.uniform(k, (), dtype, lo, hi)  # noqa: E731
        factors = dict(self.factors)
        plant = {
            name: jnp.asarray(getattr(self.nominal, name), dtype)
            * (uniform(keys[i], *factors[name]) if name in factors else 1.0)
            for i, name in enumerate(PARAM_FIELDS)
        }
        beta = uniform(keys[len(PARAM_FIELDS)], *self.beta)
        ranges = dict(self.x0_ranges)
        offset = len(PARAM_FIELDS) + 1
        x0 = State(
            *(
                uniform(keys[offset + i], *ranges[name])
                if name in ranges
                else jnp.asarray(getattr(self.x0, name), dtype)
                for i, name in enumerate(STATE_FIELDS)
            )
        )
        return Sample(plant=self.nominal.replace(**plant), beta=beta, x0=x0)


def box(
    spread: float = SWEEP_SPREAD,
    beta_deg: float = SWEEP_BETA_DEG,
    *,
    nominal: PlantParams | None = None,
    x0: State = PAPER_INITIAL_STATE,
    r_spread: float = 0.0,
    l_spread: float = 0.0,
    x0_ranges: Mapping | None = None,
) -> Box:
    """m_h, I_h, m_a, I_a each x U[1 - spread, 1 + spread]; beta ~ U[-beta_deg, beta_deg] deg.

    ``r_spread``/``l_spread`` add ranges on r and l (0: exact, the default).
    """
    if not math.isfinite(spread) or not 0 <= spread < 1:
        raise ValueError(f"spread must be in [0, 1), got {spread:g}")
    if not math.isfinite(beta_deg) or not 0 <= beta_deg < 90:
        raise ValueError(f"beta range must be in [0, 90) degrees, got {beta_deg:g}")
    factors = {name: (1 - spread, 1 + spread) for name in SCALED_FIELDS}
    for name, s in (("r", r_spread), ("l", l_spread)):
        if s:
            if not 0 < s < 1:
                raise ValueError(f"{name}_spread must be in [0, 1), got {s:g}")
            factors[name] = (1 - s, 1 + s)
    b = math.radians(beta_deg)
    return Box(
        nominal=nominal or pendulum(),
        factors=tuple(factors.items()),
        beta=(-b, b),
        x0=x0,
        x0_ranges=tuple((x0_ranges or {}).items()),
    )


def scenario_box(
    scenario: str, spread: float = SWEEP_SPREAD, beta_deg: float = SWEEP_BETA_DEG, *, nominal=None
) -> Box:
    """:func:`box` for tuning and falsification on ``scenario`` (a name of
    :data:`~hoopjax.plants.hoop.defaults.SCENARIOS`): every hoop scenario starts from the paper's
    initial state, so the scenario changes the reference only."""
    if scenario not in SCENARIOS:
        raise ValueError(f"scenario must be one of {', '.join(SCENARIOS)}, got {scenario!r}")
    return box(spread, beta_deg, nominal=nominal)


@dataclasses.dataclass(frozen=True)
class Grid(HoopDistribution):
    """The Cartesian product of fixed values (row-major in the order plant, beta, x0).

    ``factors``: name -> values multiplying the nominal parameter; ``beta``:
    values in rad; ``x0_values``: state component -> absolute values.
    """

    nominal: PlantParams = pendulum()
    factors: tuple = ()
    beta: tuple = (0.0,)
    x0: State = PAPER_INITIAL_STATE
    x0_values: tuple = ()

    def __post_init__(self):
        factors = _pairs(dict(self.factors), PARAM_FIELDS, "plant parameter")
        x0_values = _pairs(dict(self.x0_values), STATE_FIELDS, "state component")
        clean = lambda values: tuple(float(v) for v in np.atleast_1d(values))  # noqa: E731
        object.__setattr__(self, "factors", tuple((k, clean(v)) for k, v in factors))
        object.__setattr__(self, "x0_values", tuple((k, clean(v)) for k, v in x0_values))
        object.__setattr__(self, "beta", clean(self.beta))
        object.__setattr__(self, "x0", State(*(float(v) for v in self.x0)))
        for name, values in self.axes:
            if not values or not all(math.isfinite(v) for v in values):
                raise ValueError(f"grid axis {name} needs finite values")
        if any(v <= 0 for _, values in self.factors for v in values):
            raise ValueError("grid factors must be positive")
        if any(abs(b) >= math.pi / 2 for b in self.beta):
            raise ValueError("|beta| must be below 90 degrees")

    @property
    def axes(self) -> tuple:
        return (*self.factors, ("beta", self.beta), *self.x0_values)

    @property
    def size(self) -> int:
        return math.prod(len(values) for _, values in self.axes)

    def draw(self, key, index, dtype=jnp.float32) -> Sample:
        del key
        picked = {}
        rest = jnp.asarray(index)
        for name, values in reversed(self.axes):
            picked[name] = jnp.asarray(values, dtype)[rest % len(values)]
            rest = rest // len(values)
        plant = {
            name: jnp.asarray(getattr(self.nominal, name), dtype) * picked.get(name, 1.0)
            for name in PARAM_FIELDS
        }
        x0 = State(*(picked.get(name, jnp.asarray(getattr(self.x0, name), dtype)) for name in STATE_FIELDS))
        return Sample(plant=self.nominal.replace(**plant), beta=picked["beta"], x0=x0)


def box_from(
    identification: Mapping,
    standard_errors: float = BOX_STANDARD_ERRORS,
    beta_deg: float = SWEEP_BETA_DEG,
    *,
    nominal: PlantParams | None = None,
    x0: State = PAPER_INITIAL_STATE,
) -> Box:
    """The box of what an identification (``identify.json``, parsed) leaves uncertain: each
    identified plant parameter ``v`` within ``standard_errors`` of its standard error, in the
    coordinate it was fitted in (``v x exp(+-k s/v)``); every other parameter at ``nominal``'s
    value (pass the identified robot file's model); the incline ~ U[-beta_deg, beta_deg] deg (the
    incline of the log's floor is not the robot's). A parameter the log could not determine
    stays at ``nominal``'s value."""
    if not math.isfinite(standard_errors) or standard_errors <= 0:
        raise ValueError(f"the box spans a positive number of standard errors, got {standard_errors:g}")
    if not math.isfinite(beta_deg) or not 0 <= beta_deg < 90:
        raise ValueError(f"beta range must be in [0, 90) degrees, got {beta_deg:g}")
    model = identification.get("config", {}).get("model")
    if model != NAME:
        raise ValueError(f"the identification is of the model {model!r}, not of the {NAME}")
    parameters = identification.get("parameters")
    if not isinstance(parameters, Mapping):
        raise ValueError("the identification has no parameters block")
    nominal = nominal or pendulum()
    centre, factors = {}, {}
    for name, entry in parameters.items():
        if name not in PARAM_FIELDS or not entry.get("identifiable"):
            continue
        value, error = entry.get("value"), entry.get("std_error")
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in (value, error)) or value <= 0:
            raise ValueError(f"the identification's {name} has no finite positive value and standard error")
        half = standard_errors * error / value
        centre[name] = float(value)
        factors[name] = (math.exp(-half), math.exp(half))
    b = math.radians(beta_deg)
    return Box(nominal=nominal.replace(**centre), factors=tuple(factors.items()), beta=(-b, b), x0=x0)
