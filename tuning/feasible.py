r"""A smooth map from unconstrained R^3 onto gains that satisfy the paper's conditions.

With ``u = (u_d, u_I, u_p)`` and ``sigma`` the logistic function:

.. math::

    k_d = k_{d,lo} + (k_{d,hi} - k_{d,lo})\,\sigma(u_d)

    k_I = \bar k_I(k_d)\,(m + (1 - 2m)\,\sigma(u_I)), \qquad \bar k_I = k_d^3 (1 - \delta^2)/\mu

    k_p = (1 + m)\,\mathrm{smax}(k_1, k_2, 2\kappa k_d^2) + s_p\,\sigma(u_p)

``smax(a) = t log sum exp(a / t) >= max(a)`` (t a fraction of the mean bound)
keeps the map smooth while never undercutting the true maximum, so every
image satisfies (kICond) and (kpCond) with relative margin ``m``. The box on
k_d and the span ``s_p`` on k_p keep the closed loop inside the range where
the sweep's RK4 step stays accurate. :meth:`FeasibleGains.inverse` maps
feasible gains back (for starting points).
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import jax
import jax.numpy as jnp

from hoopjax import plants
from hoopjax.conditions import Constants, bounds, ki_upper_bound, kp_lower_bounds
from hoopjax.control import Gains
from hoopjax.plants import DEFAULT_PLANT
from tuning.config import GAIN_UNITS
from tuning.parametrization import ControllerParametrization


def _smooth_max(values, temperature):
    stacked = jnp.stack(values)
    return temperature * jax.nn.logsumexp(stacked / temperature, axis=0)


@dataclasses.dataclass(frozen=True)
class FeasibleGains(ControllerParametrization):
    """The parametrization for plant ``model``; ``constants`` are those of its
    ``conditions.default_constants`` (the hoop's: :func:`hoopjax.conditions.default_constants`)."""

    controller_name: ClassVar[str] = "pid"
    units: ClassVar[dict] = GAIN_UNITS

    constants: Constants
    margin: float = 0.02
    kd_range: tuple = (0.5, 25.0)
    kp_span: float = 60.0
    smoothing: float = 0.02
    model: str = DEFAULT_PLANT  #: whose PID the gains make (its ``controllers.controller``)

    def _key(self) -> tuple:
        # Every field, as plain floats: the constants are arrays, which do not hash.
        constants = tuple(float(x) for x in self.constants)
        kd_range = tuple(float(x) for x in self.kd_range)
        return constants, float(self.margin), kd_range, float(self.kp_span), float(self.smoothing), self.model

    def __hash__(self):
        return hash(self._key())

    def __eq__(self, other):
        return isinstance(other, FeasibleGains) and self._key() == other._key()

    def _kp_floor(self, kd, ki):
        lows = kp_lower_bounds(kd, ki, self.constants)
        temperature = self.smoothing * (lows[0] + lows[1] + lows[2]) / 3.0 + 1e-12
        return (1.0 + self.margin) * _smooth_max(lows, temperature)

    def __call__(self, u) -> Gains:
        u = jnp.asarray(u)
        lo, hi = self.kd_range
        kd = lo + (hi - lo) * jax.nn.sigmoid(u[0])
        m = self.margin
        ki = ki_upper_bound(kd, self.constants) * (m + (1.0 - 2.0 * m) * jax.nn.sigmoid(u[1]))
        kp = self._kp_floor(kd, ki) + self.kp_span * jax.nn.sigmoid(u[2])
        return Gains(kp=kp, kd=kd, ki=ki)

    def controller(self, params: Gains, nominal):
        return plants.load(self.model).controllers.controller("pid", nominal, params)

    def start(self, config):
        return self.inverse(Gains(*config.init))

    def baseline(self) -> tuple:
        return Gains(), "paper"

    def describe(self, params: Gains) -> dict:
        return {"kp": float(params.kp), "kd": float(params.kd), "ki": float(params.ki)}

    def conditions(self, params: Gains) -> dict:
        b = bounds(params, self.constants)
        return {
            "constants": {k: float(v) for k, v in self.constants._asdict().items()},
            "satisfied": bool(b.satisfied),
            "ki_max": float(b.ki_max),
            "kp_min": float(b.kp_min),
        }

    def inverse(self, gains: Gains):
        """u with ``self(u) == gains``; ValueError if the gains lie outside the image."""
        logit = lambda p: jnp.log(p) - jnp.log1p(-p)  # noqa: E731
        lo, hi = self.kd_range
        kd, ki, kp = (jnp.asarray(float(x)) for x in (gains.kd, gains.ki, gains.kp))
        m = self.margin
        p_d = (kd - lo) / (hi - lo)
        p_i = (ki / ki_upper_bound(kd, self.constants) - m) / (1.0 - 2.0 * m)
        p_p = (kp - self._kp_floor(kd, ki)) / self.kp_span
        for name, p in (("kd", p_d), ("ki", p_i), ("kp", p_p)):
            if not 0.0 < float(p) < 1.0:
                b = bounds(gains, self.constants)
                raise ValueError(
                    f"gains (kp={float(kp):g}, kd={float(kd):g}, ki={float(ki):g}) are outside "
                    f"the tuning region ({name}): need {lo:g} < kd < {hi:g}, "
                    f"{m:g} ki_max < ki < {1 - m:g} ki_max "
                    f"(ki_max = {float(b.ki_max):.4g}), {1 + m:g} kp_min < kp < that + {self.kp_span:g} "
                    f"(kp_min = {float(b.kp_min):.4g})"
                )
        return jnp.stack([logit(p_d), logit(p_i), logit(p_p)])
