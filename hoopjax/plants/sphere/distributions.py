"""The sphere's distributions of plants, inclines and initial states for Monte-Carlo sweeps.

:class:`Box` draws each listed parameter as a factor of its nominal value, the slope ``beta`` and
the direction ``psi`` along which the plane rises, independently and uniformly; a rollout's draw
folds its index into the seed key (so it does not depend on chunking, device or process count).
It implements :class:`~hoopjax.core.AbstractBox`: ``at(z)`` maps the unit cube onto it,
differentiably. The sweep's reference is the origin, from rest at ``x0_position`` (default 3 m
away: the ``go_to_point`` scenario).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hoopjax._pytree import cast_floats
from hoopjax.core import AbstractBox, Case, Gains, fixed_point
from hoopjax.core._distribution import check_range
from hoopjax.plants.sphere._params import PARAM_FIELDS, SphereParams
from hoopjax.plants.sphere._plant import Sphere
from hoopjax.plants.sphere.controllers import controller
from hoopjax.plants.sphere.defaults import (
    BOX_FIELDS,
    MOMENT_FIELDS,
    NAME,
    START_POSITION,
    SWEEP_BETA_DEG,
    SWEEP_SPREAD,
)
from hoopjax.plants.sphere.scenarios import at_rest, reference


class SphereSample(NamedTuple):
    """One rollout's true plant, slope and its direction (rad), and start position (m)."""

    plant: SphereParams
    beta: jnp.ndarray
    psi: jnp.ndarray
    position: jnp.ndarray


@dataclasses.dataclass(frozen=True)
class Box(AbstractBox):
    """Independent uniform draws: ``factors`` name -> (low, high) multiplying the nominal value
    of a parameter or of one of the pendulum's second moments ``S_1, S_2, S_3``
    (:meth:`SphereParams.second_moments`; the default, so that every draw is a body: scaled
    moments keep the triangle inequality, scaled principal inertias need not); the others stay
    exact. ``beta`` and ``psi`` (low, high) in rad; the start ``x0_position`` (m), at rest with
    both attitudes the identity."""

    nominal: SphereParams = SphereParams()
    factors: tuple = tuple((name, (1 - SWEEP_SPREAD, 1 + SWEEP_SPREAD)) for name in BOX_FIELDS)
    beta: tuple = (0.0, math.radians(SWEEP_BETA_DEG))
    psi: tuple = (0.0, 2 * math.pi)
    x0_position: tuple = START_POSITION

    model = NAME
    size = None

    def report(self, sample: SphereSample) -> dict:
        """Every parameter but ``g`` (never uncertain), the slope ``beta_deg`` and its direction
        ``psi_deg``."""
        plant = {name: float(getattr(sample.plant, name)) for name in PARAM_FIELDS if name != "g"}
        angles = {"beta_deg": math.degrees(float(sample.beta)), "psi_deg": math.degrees(float(sample.psi))}
        return {"plant": plant, **angles}

    def __post_init__(self):
        factors = tuple(sorted(dict(self.factors).items()))
        known = (*PARAM_FIELDS, *MOMENT_FIELDS)
        for name, bounds in factors:
            if name not in known:
                raise ValueError(f"unknown sphere parameter {name!r}; known: {', '.join(known)}")
            check_range(name, bounds, positive=True)
        names = dict(factors)
        if any(m in names for m in MOMENT_FIELDS) and any(j in names for j in ("J_1", "J_2", "J_3")):
            raise ValueError("the box scales the pendulum's inertia as its principal inertias J_1, J_2, J_3 "
                             "or as its second moments S_1, S_2, S_3, not both")  # fmt: skip
        object.__setattr__(self, "factors", factors)
        lo, hi = check_range("beta", self.beta)
        if max(abs(lo), abs(hi)) >= math.pi / 2:
            raise ValueError(f"|beta| must be below 90 degrees, got range ({lo:g}, {hi:g}) rad")
        check_range("psi", self.psi)
        position = tuple(float(v) for v in self.x0_position)
        if len(position) != 2 or not all(math.isfinite(v) for v in position):
            raise ValueError(f"x0_position must be two finite numbers (m), got {self.x0_position!r}")
        object.__setattr__(self, "x0_position", position)

    @property
    def coordinates(self) -> tuple:
        """Each factor (a multiple of the nominal value), then beta and psi (rad)."""
        return (*self.factors, ("beta", tuple(self.beta)), ("psi", tuple(self.psi)))

    def at(self, z, dtype=jnp.float32) -> SphereSample:
        z = jnp.asarray(z, dtype)
        lo_hi = [bounds for _, bounds in self.coordinates]
        value = [lo + (hi - lo) * z[i] for i, (lo, hi) in enumerate(lo_hi)]
        n = len(self.factors)
        nominal = cast_floats(self.nominal, dtype)
        factor = {name: value[i] for i, (name, _) in enumerate(self.factors)}
        plant = nominal.replace(**{name: getattr(nominal, name) * f for name, f in factor.items()
                                   if name not in MOMENT_FIELDS})  # fmt: skip
        if any(name in factor for name in MOMENT_FIELDS):
            moments = nominal.second_moments()
            plant = plant.with_second_moments(
                *(S * factor.get(name, 1.0) for S, name in zip(moments, MOMENT_FIELDS, strict=True))
            )
        return SphereSample(plant, value[n], value[n + 1], jnp.asarray(self.x0_position, dtype))

    def draw(self, key, index, dtype=jnp.float32) -> SphereSample:
        z = jax.random.uniform(jax.random.fold_in(key, index), (self.dimension,), dtype)
        return self.at(z, dtype)

    def case(self, sample: SphereSample) -> Case:
        """The sphere on its incline, at rest at the start."""
        x0 = at_rest(sample.position, jnp.result_type(sample.position))
        return Case(plant=Sphere(params=sample.plant, beta=sample.beta, psi=sample.psi), x0=x0)

    def nominal_case(self) -> Case:
        """The nominal sphere on level ground from the start."""
        position = jnp.asarray(self.x0_position)
        return self.case(SphereSample(self.nominal, jnp.asarray(0.0), jnp.asarray(0.0), position))

    def columns(self, sample: SphereSample) -> dict:
        """Every plant parameter, ``beta`` and ``psi`` (rad) and the start ``x0_x``, ``x0_y`` (m)."""
        out = {name: np.asarray(getattr(sample.plant, name)) for name in PARAM_FIELDS}
        out.update(beta=np.asarray(sample.beta), psi=np.asarray(sample.psi))
        position = np.asarray(sample.position)
        out.update(x0_x=position[..., 0], x0_y=position[..., 1])
        return out

    def nominal_controller(self, gains: Gains | None = None):
        """The geometric PID with ``gains`` (default: the paper's) on the nominal model."""
        return controller("pid", self.nominal, gains)

    def reference(self):
        """The origin of the plane."""
        return fixed_point(jnp.zeros(2))


def box(
    spread: float = SWEEP_SPREAD,
    beta_deg: float = SWEEP_BETA_DEG,
    *,
    nominal: SphereParams | None = None,
    l_spread: float = 0.0,
    x0_position=START_POSITION,
) -> Box:
    """m_s, I_s, m_a and the pendulum's second moments S_1, S_2, S_3 each x U[1 - spread, 1 + spread]
    (and l x U[1 -+ l_spread]); the slope ~ U[0, beta_deg] deg rising along psi ~ U[0, 360) deg;
    from rest at ``x0_position``."""
    if not math.isfinite(spread) or not 0 <= spread < 1:
        raise ValueError(f"spread must be in [0, 1), got {spread:g}")
    if not math.isfinite(beta_deg) or not 0 <= beta_deg < 90:
        raise ValueError(f"beta range must be in [0, 90) degrees, got {beta_deg:g}")
    factors = {name: (1 - spread, 1 + spread) for name in BOX_FIELDS}
    if l_spread:
        if not 0 < l_spread < 1:
            raise ValueError(f"l_spread must be in [0, 1), got {l_spread:g}")
        factors["l"] = (1 - l_spread, 1 + l_spread)
    return Box(
        nominal=nominal or SphereParams(),
        factors=tuple(factors.items()),
        beta=(0.0, math.radians(beta_deg)),
        x0_position=tuple(x0_position),
    )


def scenario_box(
    scenario: str, spread: float = SWEEP_SPREAD, beta_deg: float = SWEEP_BETA_DEG, *, nominal=None
) -> Box:
    """:func:`box` for tuning and falsification on ``scenario``: from rest where that scenario
    starts (:func:`~hoopjax.plants.sphere.scenarios.reference`)."""
    return box(spread, beta_deg, nominal=nominal, x0_position=reference(scenario)[1])
