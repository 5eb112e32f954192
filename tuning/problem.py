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

from hoopjax import plants
from hoopjax.core import AbstractDistribution
from hoopjax.plants import DEFAULT_PLANT
from hoopjax.simulation import Hardware
from hoopjax.sweeps import sweep
from tuning.config import TuneConfig
from tuning.objective import Batch, Objective, draw_batch
from tuning.parametrization import ControllerParametrization, check_tunable, for_controller

VALIDATION_SEED_OFFSET = 1_000_003  #: held-out rollouts come from another seed than any training batch


@dataclasses.dataclass(frozen=True)
class TuningProblem:
    """The settings, the controller's model (default: plant ``model``'s nominal one, for the hoop
    the paper's pendulum hoop) and the robot's hardware (default: the ideal loop) of a tuning run
    on plant ``model`` (a name of :func:`hoopjax.plants.names`); ``box``: the distribution of the
    training and held-out rollouts (default: the plant's sweep box about ``nominal`` of
    ``config.spread`` and ``config.beta_deg``, started as ``config.scenario`` starts; e.g.
    ``box_from`` an identification); ``description``: what checkpoints and reports record of them
    (not part of its identity). ValueError when the settings do not fit the plant (its scenarios,
    its controllers) or ``nominal`` is not that plant's model."""

    config: TuneConfig = TuneConfig()
    nominal: object = None
    hardware: Hardware = Hardware()
    description: dict = dataclasses.field(default_factory=dict, compare=False, hash=False)
    box: object = None
    model: str = DEFAULT_PLANT

    def __post_init__(self):
        default = plants.load(self.model).nominal_model(None)
        if self.nominal is None:
            object.__setattr__(self, "nominal", default)
        if self.hardware is None:
            object.__setattr__(self, "hardware", Hardware())
        expected = type(default)
        if not isinstance(self.nominal, expected):
            raise ValueError(f"the {self.model}'s nominal model is a {expected.__name__}, "
                             f"got {type(self.nominal).__name__}")  # fmt: skip
        if not isinstance(self.config, TuneConfig):
            raise ValueError(f"a tuning problem takes a TuneConfig, got {type(self.config).__name__}")
        self.config.validate(self.model)
        check_tunable(self.config.controller, self.model)
        if self.box is not None and not isinstance(self.box, AbstractDistribution):
            raise ValueError(f"box must be a distribution (hoopjax.core.AbstractDistribution), got "
                             f"{type(self.box).__name__}")  # fmt: skip
        if self.box is not None and self.box.model != self.model:
            raise ValueError(f"the box is the {self.box.model}'s, and the problem the {self.model}'s")

    @property
    def plant(self):
        """The package of the plant's folder (:func:`hoopjax.plants.load`)."""
        return plants.load(self.model)

    @functools.cached_property
    def parametrization(self) -> ControllerParametrization:
        """What the tuned coordinates mean for ``config.controller`` (PID gains, LQI weights)."""
        return for_controller(self.config.controller, self.nominal, self.model)

    def reference(self):
        """The reference of ``config.scenario`` (what the training and held-out rollouts track)."""
        return self.plant.scenarios.reference_of(self.config.scenario)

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
            model=self.model,
        )

    @functools.cached_property
    def distribution(self):
        """The box the training and held-out rollouts come from (``box``, else the plant's sweep
        box about ``nominal``, started as the scenario starts)."""
        if self.box is not None:
            return self.box
        c = self.config
        return self.plant.distributions.scenario_box(c.scenario, c.spread, c.beta_deg, nominal=self.nominal)

    def training_batch(self, draw: int = 0) -> Batch:
        """The ``draw``-th fixed training batch (redrawn every ``resample_every`` iterations)."""
        return draw_batch(self.distribution, self.config.n_train, seed=self.config.seed * 7919 + draw)

    def held_out(self, gains):
        """The sweep (a :class:`hoopjax.sweeps.SweepResult`) of ``gains`` (the parameters of
        ``config.controller``) on the held-out batch: horizon ``T_val``, the plant's sweep step
        (or the training step for a robot's loop)."""
        c = self.config
        return sweep(
            self.distribution,
            n=c.n_val,
            seed=c.seed + VALIDATION_SEED_OFFSET,
            controller=self.parametrization.controller(gains, self.distribution.nominal),
            T=c.T_val,
            reference=self.reference(),
            # The robot's loop is scored at its training step (a sampled controller or an inductive
            # motor needs it); the ideal loop at the sweep's step, as always.
            dt=self.plant.defaults.SWEEP_DT if self.hardware == Hardware() else c.dt_train,
            hardware=self.hardware,
            progress=False,
        )


def as_problem(config, nominal=None, hardware=None, description=None) -> TuningProblem:
    """``config`` if it is a :class:`TuningProblem` already (then the others must be None), else the
    hoop's problem of the :class:`~tuning.config.TuneConfig` ``config`` with these (another
    plant's: build its :class:`TuningProblem`)."""
    if isinstance(config, TuningProblem):
        if nominal is not None or hardware is not None or description is not None:
            raise ValueError("give the nominal model, hardware and description inside the TuningProblem")
        return config
    if not isinstance(config, TuneConfig):
        raise ValueError(f"a tuning run takes a TuneConfig or a TuningProblem, got {type(config).__name__}")
    return TuningProblem(config, nominal, hardware or Hardware(), description or {})
