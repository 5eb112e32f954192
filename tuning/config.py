"""The settings of a tuning run (no JAX import: the command line reads its defaults for --help)."""

from __future__ import annotations

import dataclasses

import numpy as np

GRAD_MODES = ("forward", "reverse")
#: The sweep's RK4 step (hoopjax.sweeps.DEFAULT_DT, equal by test), the held-out score's step.
SWEEP_DT = 0.0025


@dataclasses.dataclass(frozen=True)
class TuneConfig:
    """Everything that defines a tuning run (stored in its checkpoint; resume checks it)."""

    init: tuple = (4.0, 2.0, 0.5)
    iters: int = 120
    n_train: int = 256
    n_val: int = 2048
    seed: int = 0
    grad: str = "forward"
    learning_rate: float = 0.1
    clip_norm: float = 1.0
    clip_factor: float = 3.0
    resample_every: int = 0
    validate_every: int = 10
    checkpoint_every: int = 5
    T_train: float = 40.0
    dt_train: float = SWEEP_DT  # the score's step: a coarser one under-counts divergence
    energy_weight: float = 0.0
    speed_weight: float = 1.0
    tail_weight: float = 1.0
    failure_weight: float = 20.0
    patience: int = 30  #: stop after this many iterations without a new best loss (0: never)

    def validate(self) -> None:
        if self.grad not in GRAD_MODES:
            raise ValueError(f"grad must be one of {', '.join(GRAD_MODES)}, got {self.grad!r}")
        if isinstance(self.patience, bool) or not isinstance(self.patience, int) or self.patience < 0:
            raise ValueError(f"patience must be a non-negative integer, got {self.patience!r}")
        for name in ("iters", "n_train", "n_val", "validate_every", "checkpoint_every"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if self.seed < 0 or self.resample_every < 0:
            raise ValueError("seed and resample_every must be non-negative")
        for name in ("learning_rate", "clip_norm", "clip_factor", "T_train", "dt_train"):
            if not np.isfinite(getattr(self, name)) or getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive and finite, got {getattr(self, name)!r}")
        for name in ("energy_weight", "speed_weight", "tail_weight", "failure_weight"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be non-negative and finite, got {value!r}")
        init = tuple(self.init)
        if len(init) != 3 or not all(np.isfinite(float(x)) and float(x) > 0 for x in init):
            raise ValueError(f"init must be three positive finite gains (kp, kd, ki), got {self.init!r}")
