"""Monte-Carlo robustness sweeps: sharded batch rollouts of any distribution, and outcomes.

A distribution implements :class:`hoopjax.core.AbstractDistribution`; each plant's folder
defines its own. The hoop's :class:`Box`, :class:`Grid`, :class:`Sample` and :func:`box`
(:mod:`hoopjax.plants.hoop.distributions`) are also importable from here, as they always were.
"""

from hoopjax._lazy import lazy_module
from hoopjax.core import AbstractDistribution, Case
from hoopjax.sweeps._sweep import (
    AXIS,
    SENSOR_STREAM,
    ChunkInputs,
    Criteria,
    ShardRunner,
    SweepResult,
    chunk_inputs,
    compile_chunk_runner,
    failure_margin,
    initialize_distributed,
    outcome,
    sweep,
)

_HOOP = {"hoopjax.plants.hoop.distributions": ("Box", "Grid", "Sample", "box")}

__all__ = [
    "AXIS",
    "SENSOR_STREAM",
    "AbstractDistribution",
    "Box",
    "Case",
    "ChunkInputs",
    "Criteria",
    "Grid",
    "Sample",
    "ShardRunner",
    "SweepResult",
    "box",
    "chunk_inputs",
    "compile_chunk_runner",
    "failure_margin",
    "initialize_distributed",
    "outcome",
    "sweep",
]
__getattr__, __dir__ = lazy_module(__name__, globals(), _HOOP)
