"""Monte-Carlo robustness sweeps: distributions, sharded batch rollouts, outcomes."""

from hoopjax.sweeps._distribution import AbstractDistribution
from hoopjax.sweeps._distributions import Box, Grid, Sample, box
from hoopjax.sweeps._sweep import (
    AXIS,
    DEFAULT_DT,
    SENSOR_STREAM,
    ChunkInputs,
    Criteria,
    ShardRunner,
    SweepResult,
    chunk_inputs,
    compile_chunk_runner,
    initialize_distributed,
    outcome,
    sweep,
)

__all__ = [
    "AXIS",
    "DEFAULT_DT",
    "SENSOR_STREAM",
    "AbstractDistribution",
    "Box",
    "ChunkInputs",
    "Criteria",
    "Grid",
    "Sample",
    "ShardRunner",
    "SweepResult",
    "box",
    "chunk_inputs",
    "compile_chunk_runner",
    "initialize_distributed",
    "outcome",
    "sweep",
]
