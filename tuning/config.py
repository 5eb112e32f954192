"""The settings of a tuning run (no JAX import: the command line reads its defaults for --help)."""

from __future__ import annotations

import dataclasses

import numpy as np

from hoopjax import plants
from hoopjax.plants import DEFAULT_PLANT
from hoopjax.plants.hoop.defaults import (
    GAIN_UNITS,
    SWEEP_BETA_DEG,
    SWEEP_DT,
    SWEEP_SPREAD,
    SWEEP_T,
    TUNE_INIT,
)

GRAD_MODES = ("forward", "reverse")
#: The training-gradient estimators (tuning.gradients).
GRADIENTS = ("clipped", "windowed", "smoothed")


#: Bytes a training rollout holds in a step (its state, stages and derivative directions),
#: generously; in reverse mode, plus this per step for the checkpointed carry.
BYTES_PER_TRAINING_ROLLOUT = 8192
BYTES_PER_REVERSE_STEP = 256


@dataclasses.dataclass(frozen=True)
class TuneConfig:
    """Everything that defines a tuning run (stored in its checkpoint; resume checks it). The
    defaults are the hoop's; :meth:`for_model` gives another plant's."""

    #: What is tuned: the PID's gains, or the LQI's weights (tuning.parametrization).
    controller: str = "pid"
    init: tuple = TUNE_INIT  #: the PID's starting gains (the LQI starts at its default weights)
    iters: int = 120
    n_train: int = 256
    n_val: int = 2048
    seed: int = 0
    grad: str = "forward"
    gradient: str = "smoothed"  #: the estimator: clipped, windowed or smoothed (tuning.gradients)
    window: float = 5.0  #: s, windowed: between cuts of the state's sensitivity
    sigma: float = 0.2  #: smoothed: Gaussian perturbation of the unconstrained gains
    learning_rate: float = 0.1
    clip_norm: float = 1.0
    clip_factor: float = 3.0
    resample_every: int = 0
    validate_every: int = 10
    checkpoint_every: int = 5
    T_train: float = SWEEP_T
    dt_train: float = SWEEP_DT  # the score's step: a coarser one under-counts divergence
    T_val: float = SWEEP_T  #: s, horizon of the held-out score (the sweep's)
    spread: float = SWEEP_SPREAD  #: m_h, I_h, m_a, I_a x U[1 - spread, 1 + spread] (training and score)
    beta_deg: float = SWEEP_BETA_DEG  #: incline ~ U[-beta_deg, beta_deg] degrees
    scenario: str = "fixed_point"  #: the reference tracked in training and in the score
    energy_weight: float = 0.0
    effort_weight: float = 0.0  #: weight of the control effort, integral of tau^2 dt (per N^2 m^2 s)
    torque_weight: float = 0.0  #: weight of the peak |tau| (per N m)
    speed_weight: float = 1.0
    tail_weight: float = 1.0
    failure_weight: float = 20.0
    patience: int = 30  #: stop after this many iterations without a new best loss (0: never)

    @classmethod
    def for_model(cls, model: str = DEFAULT_PLANT, **fields) -> TuneConfig:
        """The settings with plant ``model``'s defaults (its sweep's horizon, step, box and first
        scenario, its tuning start), then ``fields``."""
        d = plants.defaults(model)
        defaults = {
            "init": d.TUNE_INIT, "T_train": d.SWEEP_T, "dt_train": d.SWEEP_DT, "T_val": d.SWEEP_T,
            "spread": d.SWEEP_SPREAD, "beta_deg": d.SWEEP_BETA_DEG, "scenario": d.SCENARIOS[0],
        }  # fmt: skip
        return cls(**{**defaults, **fields})

    def training_bytes(self, copies: int = 1) -> float:
        """About how many bytes one training step holds for ``copies`` batches at once (a front
        runs one per weighting): each rollout's loop state and derivative directions, and in
        reverse mode its checkpointed state at every step."""
        per_rollout = BYTES_PER_TRAINING_ROLLOUT
        if self.grad == "reverse" and self.gradient != "smoothed":
            per_rollout += BYTES_PER_REVERSE_STEP * round(self.T_train / self.dt_train)
        return float(copies) * self.n_train * per_rollout

    def require_memory(self, copies: int = 1) -> None:
        """ValueError, before any work, when a training step would not fit in memory."""
        from hoopjax._validate import require_memory

        require_memory(self.training_bytes(copies), f"training on n_train = {self.n_train} rollouts"
                       + (f" x {copies} weightings" if copies > 1 else ""),
                       "train on fewer rollouts (--n-train; 256 is the default)")  # fmt: skip

    def validate(self, model: str = DEFAULT_PLANT) -> None:
        """ValueError unless these settings can run on plant ``model`` (its scenarios and controllers)."""
        d = plants.defaults(model)
        if self.controller not in d.CONTROLLERS:
            raise ValueError(f"controller must be one of {', '.join(d.CONTROLLERS)}, got {self.controller!r}")
        if self.grad not in GRAD_MODES:
            raise ValueError(f"grad must be one of {', '.join(GRAD_MODES)}, got {self.grad!r}")
        if self.gradient not in GRADIENTS:
            raise ValueError(f"gradient must be one of {', '.join(GRADIENTS)}, got {self.gradient!r}")
        if isinstance(self.patience, bool) or not isinstance(self.patience, int) or self.patience < 0:
            raise ValueError(f"patience must be a non-negative integer, got {self.patience!r}")
        for name in ("iters", "n_train", "n_val", "validate_every", "checkpoint_every"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value < 2**31:
                raise ValueError(f"{name} must be a positive integer below 2^31, got {value!r}")
        if self.seed < 0 or self.resample_every < 0:
            raise ValueError("seed and resample_every must be non-negative")
        if self.scenario not in d.SCENARIOS:
            raise ValueError(f"scenario must be one of {', '.join(d.SCENARIOS)}, got {self.scenario!r}")
        if not (np.isfinite(self.spread) and 0 <= self.spread < 1):
            raise ValueError(f"spread must be in [0, 1), got {self.spread!r}")
        if not (np.isfinite(self.beta_deg) and 0 <= self.beta_deg < 90):
            raise ValueError(f"beta_deg must be in [0, 90), got {self.beta_deg!r}")
        for name in ("learning_rate", "clip_norm", "clip_factor", "T_train", "dt_train", "T_val", "window",
                     "sigma"):  # fmt: skip
            if not np.isfinite(getattr(self, name)) or getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive and finite, got {getattr(self, name)!r}")
        for name in ("energy_weight", "effort_weight", "torque_weight", "speed_weight", "tail_weight",
                     "failure_weight"):  # fmt: skip
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be non-negative and finite, got {value!r}")
        if self.gradient == "windowed" and not self.dt_train <= self.window < self.T_train:
            raise ValueError(f"window must be at least dt_train ({self.dt_train:g} s) and shorter than "
                             f"T_train ({self.T_train:g} s), got {self.window!r}")  # fmt: skip
        self.require_memory()
        init = tuple(self.init)
        if len(init) != 3 or not all(np.isfinite(float(x)) and float(x) > 0 for x in init):
            raise ValueError(f"init must be three positive finite gains (kp, kd, ki), got {self.init!r}")


#: Units and definitions of the fields of gains.json (tune) and of its held-out scores.
REPORT_UNITS = {
    **GAIN_UNITS,
    "val_success_rate": "fraction of the held-out rollouts that succeed (the sweep's definition)",
    "val_diverged_rate": "fraction of the held-out rollouts that diverge",
    "val_mean_capped_ise": "m^2 s: mean ISE, a failed rollout counting the cap",
    "val_max_abs_tau_p95": "N m: 95th percentile of the peak |tau| of the surviving rollouts",
    "val_rms_error": "m: sqrt(mean ISE / T) of the surviving rollouts",
    "*_se": "one standard error of the field it follows (binomial for rates, of the mean for ISE)",
    "loss": "m^2 s: the training objective, per rollout capped ISE plus the weighted terms",
    "ki_max, kp_min": "the bounds of (kICond) and (kpCond) at these gains, in the gains' units",
    "tuned_minus_paper, tuned_minus_default": "the tuned score minus the baseline's (the paper's gains, "
    "the LQI's default weights) on the same held-out rollouts",
    "T, T_train, T_val, dt, dt_train": "s",
    "beta_deg": "deg",
    "wall_time_s": "s",
}

#: Falsification's defaults: what the searches climb, the searches, starts, ascent steps, Adam step.
FALSIFY_TARGET, FALSIFY_METHODS = "margin", ("gradient", "cmaes")
FALSIFY_STARTS, FALSIFY_ITERS, FALSIFY_STEP = 16, 20, 0.1

#: Units and definitions of the fields of each worst.json entry (falsify; ``plant``, the angles:
#: :func:`worst_units`).
WORST_UNITS = {
    "value": "the searched target at the point, by the search's own evaluation: the failure margin "
    "(positive: failed) or the cost (m^2 s: the training objective, capped ISE plus the weighted terms)",
    "margin": "the failure margin of the rerun (hoopjax.sweeps.failure_margin): positive exactly where "
    "the rollout failed (diverged or lost track), 1 - t_f / (T + dt) then; in [-1, 0] otherwise",
    "method": "the search that found the point: gradient, cmaes or random",
    "ise": "m^2 s",
    "failure_time": "s (null: the rollout did not fail)",
    "z": "the point in the box's unit cube, in the order of z_names (0: a range's low end, 1: its high end)",
}


def worst_units(model: str = DEFAULT_PLANT) -> dict:
    """:data:`WORST_UNITS` with plant ``model``'s parameters and incline angles."""
    d = plants.defaults(model)
    plant = ", ".join(f"{name} in {unit}" for name, unit in d.PARAMETER_UNITS.items() if name != "g")
    angles = {f"{name}_deg": f"deg: {d.INCLINE_HELP[name]}" for name in d.INCLINE_DEG}
    return {"plant": plant, **angles, **WORST_UNITS}
