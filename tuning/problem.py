"""A tuning problem, built once at a run's entry point and passed down.

What a run is about: its settings (:class:`~tuning.config.TuneConfig`), the controller's model,
the robot's hardware and a JSON-ready description of them (stored in checkpoints and reports);
and what follows from them, each made in one place: the training objective, the box the
training and held-out rollouts come from, the controller's parametrization, the training batches
and the held-out sweep. ``tune``, ``tune_front``, ``tune_adversarial``, ``falsify`` and the
command line build one and hand it to everything below them.
"""

from __future__ import annotations

import dataclasses
import functools

from hoopjax.control import SCENARIO_REFERENCES
from hoopjax.model import pendulum
from hoopjax.plants.hoop.defaults import SWEEP_DT
from hoopjax.simulation import Hardware
from hoopjax.sweeps import sweep
from tuning.config import TuneConfig
from tuning.objective import Batch, Objective, default_training_distribution, draw_batch
from tuning.parametrization import ControllerParametrization, for_controller

VALIDATION_SEED_OFFSET = 1_000_003  #: held-out rollouts come from another seed than any training batch


@dataclasses.dataclass(frozen=True)
class TuningProblem:
    """The settings, the controller's model (default: the paper's pendulum hoop) and the robot's
    hardware (default: the ideal loop) of a tuning run; ``box``: the distribution of the training
    and held-out rollouts (default: the sweep's box about ``nominal`` of ``config.spread`` and
    ``config.beta_deg``; e.g. ``box_from`` an identification); ``description``: what checkpoints
    and reports record of them (not part of its identity)."""

    config: TuneConfig = TuneConfig()
    nominal: object = None
    hardware: Hardware = Hardware()
    description: dict = dataclasses.field(default_factory=dict, compare=False, hash=False)
    box: object = None

    def __post_init__(self):
        if self.nominal is None:
            object.__setattr__(self, "nominal", pendulum())
        if self.hardware is None:
            object.__setattr__(self, "hardware", Hardware())

    @functools.cached_property
    def parametrization(self) -> ControllerParametrization:
        """What the tuned coordinates mean for ``config.controller`` (PID gains, LQI weights)."""
        return for_controller(self.config.controller, self.nominal)

    @functools.cached_property
    def objective(self) -> Objective:
        """The training cost the run minimizes."""
        c = self.config
        return Objective(
            hardware=self.hardware,
            parametrization=self.parametrization,
            nominal=self.nominal,
            T=c.T_train,
            dt=c.dt_train,
            energy_weight=c.energy_weight,
            speed_weight=c.speed_weight,
            tail_weight=c.tail_weight,
            failure_weight=c.failure_weight,
            effort_weight=c.effort_weight,
            torque_weight=c.torque_weight,
            scenario=c.scenario,
        )

    @functools.cached_property
    def distribution(self):
        """The box the training and held-out rollouts come from (``box``, else the sweep's about
        ``nominal``)."""
        if self.box is not None:
            return self.box
        return default_training_distribution(self.nominal, self.config.spread, self.config.beta_deg)

    def training_batch(self, draw: int = 0) -> Batch:
        """The ``draw``-th fixed training batch (redrawn every ``resample_every`` iterations)."""
        return draw_batch(self.distribution, self.config.n_train, seed=self.config.seed * 7919 + draw)

    def held_out(self, gains):
        """The sweep (a :class:`hoopjax.sweeps.SweepResult`) of ``gains`` (the parameters of
        ``config.controller``) on the held-out batch: horizon ``T_val``, dt 2.5 ms (or the
        training step for a robot's loop)."""
        c = self.config
        return sweep(
            self.distribution,
            n=c.n_val,
            seed=c.seed + VALIDATION_SEED_OFFSET,
            controller=self.parametrization.controller(gains, self.distribution.nominal),
            T=c.T_val,
            reference=SCENARIO_REFERENCES[c.scenario](),
            # The robot's loop is scored at its training step (a sampled controller or an inductive
            # motor needs it); the ideal loop at the sweep's 2.5 ms, as always.
            dt=SWEEP_DT if self.hardware == Hardware() else c.dt_train,
            hardware=self.hardware,
            progress=False,
        )


def as_problem(config, nominal=None, hardware=None, description=None) -> TuningProblem:
    """``config`` if it is a :class:`TuningProblem` already (then the others must be None), else the
    problem of the :class:`~tuning.config.TuneConfig` ``config`` with these."""
    if isinstance(config, TuningProblem):
        if nominal is not None or hardware is not None or description is not None:
            raise ValueError("give the nominal model, hardware and description inside the TuningProblem")
        return config
    if not isinstance(config, TuneConfig):
        raise ValueError(f"a tuning run takes a TuneConfig or a TuningProblem, got {type(config).__name__}")
    return TuningProblem(config, nominal, hardware or Hardware(), description or {})
