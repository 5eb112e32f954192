"""Monte-Carlo robustness sweeps: distributions, sharded batch rollouts, outcomes."""

from hoopjax.sweeps.distributions import Box, Grid, Sample, box
from hoopjax.sweeps.sweep import Criteria, SweepResult, initialize_distributed, outcome, sweep

__all__ = [
    "Box",
    "Criteria",
    "Grid",
    "Sample",
    "SweepResult",
    "box",
    "initialize_distributed",
    "outcome",
    "sweep",
]
