r"""What the tuner tunes: a smooth map from unconstrained coordinates onto a controller.

The optimizer (:mod:`tuning.optimize`) iterates on a vector ``u`` in R^d and never looks
inside the controller: a :class:`ControllerParametrization` says what ``u`` means. Two are
provided:

- :class:`tuning.feasible.FeasibleGains` (the default, ``--controller pid``): the geometric
  PID's gains (k_p, k_d, k_I), inside the paper's conditions (kICond), (kpCond) by
  construction;
- :class:`LQIWeights` (``--controller lqi``): the LQI's weights, ``Q = Q_0 e^{u_{1..5}}`` and
  ``R = R_0 e^{u_6}`` about the default design ``(Q_0, R_0)``
  (:data:`hoopjax.control.DEFAULT_Q`, :data:`~hoopjax.control.DEFAULT_R`), the gain ``K``
  redesigned from them at every step by a differentiable Riccati solve
  (:func:`hoopjax.plants.hoop.lqr_gain`), so gradients flow from the rollouts to the weights.

A parametrization is hashable (it is part of the compiled objective's key).
"""

from __future__ import annotations

import abc
import dataclasses
from typing import ClassVar, NamedTuple

import jax.numpy as jnp
import numpy as np

from hoopjax.plants import DEFAULT_PLANT


class ControllerParametrization(abc.ABC):
    """A smooth map ``u -> params`` and the controller those parameters make."""

    #: The controller's name on the command line (``--controller``).
    controller_name: ClassVar[str] = ""
    #: The units of the fields :meth:`describe` returns.
    units: ClassVar[dict] = {}

    @abc.abstractmethod
    def __call__(self, u):
        """The controller's parameters (a pytree) at ``u``; traceable and differentiable."""

    @abc.abstractmethod
    def controller(self, params, nominal):
        """The :class:`hoopjax.core.AbstractController` of ``params`` for the nominal model."""

    @abc.abstractmethod
    def start(self, config):
        """The ``u`` a run starts from (:class:`tuning.config.TuneConfig`)."""

    @abc.abstractmethod
    def describe(self, params) -> dict:
        """The parameters as JSON-ready floats, in :attr:`units`."""

    @abc.abstractmethod
    def baseline(self) -> tuple:
        """``(params, label)``: what a tuned result is scored against (the paper's gains, the
        default design)."""

    def conditions(self, params) -> dict:
        """What the paper's conditions say of ``params`` (default: nothing, none apply)."""
        del params
        return {}

    def extra(self, params) -> dict:
        """What else a report gives of ``params`` (default: nothing)."""
        del params
        return {}


class LQIWeightsValue(NamedTuple):
    """The LQI's weights: five on (o_e, omega_e, theta_a, omega_a, xi) and one on tau."""

    Q: jnp.ndarray
    R: jnp.ndarray


#: The names of the LQI's weights, as the reports write them.
LQI_WEIGHT_NAMES = ("q_o_e", "q_omega_e", "q_theta_a", "q_omega_a", "q_xi", "r_tau")


@dataclasses.dataclass(frozen=True)
class LQIWeights(ControllerParametrization):
    """The LQI's weights in log coordinates about the default design (``u = 0``), for one
    nominal model: its linearization and its default design, kept as plain floats (hashable,
    and fixed while the weights are traced). Build it with :meth:`for_nominal`."""

    A: tuple  #: the linearized model's A (5 x 5), rows of floats
    B: tuple  #: its B (5 floats)
    K0: tuple  #: the default weights' gains: the Riccati iteration's stabilizing start
    r: float  #: the nominal hoop radius (the LQI's omega_ref = -o_ref_dot / r)

    controller_name: ClassVar[str] = "lqi"
    units: ClassVar[dict] = {
        "q_o_e": "1/m^2", "q_omega_e": "s^2/rad^2", "q_theta_a": "1/rad^2", "q_omega_a": "s^2/rad^2",
        "q_xi": "1/(m^2 s^2)", "r_tau": "1/(N m)^2",
        "K": "N m per unit of (o_e, omega_e, theta_a, omega_a, xi): m, rad/s, rad, rad/s, m s",
    }  # fmt: skip
    dimension: ClassVar[int] = 6

    @classmethod
    def for_nominal(cls, nominal) -> LQIWeights:
        from hoopjax.control import linearization, lqi
        from hoopjax.model import PARAM_FIELDS

        concrete = nominal.replace(**{name: float(getattr(nominal, name)) for name in PARAM_FIELDS})
        A, B = linearization(concrete)
        K0 = np.asarray(lqi(concrete).K, float)
        return cls(
            A=tuple(map(tuple, A.tolist())),
            B=tuple(B.ravel().tolist()),
            K0=tuple(K0.tolist()),
            r=float(concrete.r),
        )

    def __call__(self, u) -> LQIWeightsValue:
        from hoopjax.control import DEFAULT_Q, DEFAULT_R

        u = jnp.asarray(u)
        Q = jnp.asarray(DEFAULT_Q, u.dtype) * jnp.exp(u[:5])
        return LQIWeightsValue(Q=Q, R=DEFAULT_R * jnp.exp(u[5]))

    def controller(self, params: LQIWeightsValue, nominal):
        """The LQI designed with ``params`` for this parametrization's nominal model (``nominal``
        must be that model: it is the one the design was linearized about)."""
        from hoopjax.control import LQI
        from hoopjax.plants.hoop import lqr_gain

        del nominal
        B = np.asarray(self.B)[:, None]
        K = lqr_gain(np.asarray(self.A), B, params.Q, params.R, np.asarray(self.K0))
        return LQI(K=K, r=jnp.asarray(self.r, K.dtype))

    def start(self, config):
        del config
        return jnp.zeros(self.dimension, jnp.float32)

    def extra(self, params: LQIWeightsValue) -> dict:
        """The gains K the weights design (what ``hoopjax.control.LQI(K=..., r=...)`` runs)."""
        return {"K": [float(k) for k in np.asarray(self.controller(params, None).K)], "r": self.r}

    def baseline(self) -> tuple:
        return self(jnp.zeros(self.dimension, jnp.float32)), "default"

    def describe(self, params: LQIWeightsValue) -> dict:
        values = [*np.asarray(params.Q, float).tolist(), float(params.R)]
        return dict(zip(LQI_WEIGHT_NAMES, values, strict=True))


def _feasible_gains(nominal, model: str):
    from hoopjax import plants
    from tuning.feasible import FeasibleGains

    return FeasibleGains(plants.load(model).conditions.default_constants(nominal), model=model)


def _lqi_weights(nominal, model: str):
    del model  # the hoop's only (check_tunable)
    return LQIWeights.for_nominal(nominal)


#: controller name (``--controller``) -> the parametrization of it for a nominal model of a plant.
PARAMETRIZATIONS = {"pid": _feasible_gains, "lqi": _lqi_weights}
#: The plants each parametrization is written for (None: every registered plant).
#: The LQI's weights are the hoop's (its 5-state design, redesigned by a traced Riccati solve).
TUNABLE_PLANTS = {"pid": None, "lqi": (DEFAULT_PLANT,)}


def check_tunable(name: str, model: str) -> None:
    """ValueError unless ``--controller name`` can be tuned on plant ``model``."""
    if name not in PARAMETRIZATIONS:
        raise ValueError(f"controller must be one of {', '.join(PARAMETRIZATIONS)}, got {name!r}")
    plants = TUNABLE_PLANTS[name]
    if plants is not None and model not in plants:
        raise ValueError(f"the {name.upper()}'s parameters are tuned on the {', '.join(plants)} only; "
                         f"tune the {model}'s PID (--controller pid)")  # fmt: skip


def for_controller(name: str, nominal, model: str = DEFAULT_PLANT) -> ControllerParametrization:
    """The parametrization that ``--controller name`` tunes on plant ``model``."""
    check_tunable(name, model)
    return PARAMETRIZATIONS[name](nominal, model)
