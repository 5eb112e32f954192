"""Monte-Carlo robustness sweeps: sharded batch rollouts of any distribution, outcomes, the failure
margin, and the probability of failure over a box.

A distribution implements :class:`hoopjax.core.AbstractDistribution`; each plant's folder
defines its own. The hoop's :class:`Box`, :class:`Grid`, :class:`Sample` and :func:`box`
(:mod:`hoopjax.plants.hoop.distributions`) are also importable from here, as they always were.
The public names load on first use (PEP 562), so that reading :mod:`.defaults` starts no JAX.
"""

from hoopjax._lazy import lazy_module

_EXPORTS = {
    "hoopjax.core": ("AbstractBox", "AbstractDistribution", "Case"),
    "hoopjax.sweeps._probability": (
        "CrossEntropyLevel", "CrossEntropyResult", "Estimate", "Mixture", "check_cross_entropy",
        "clopper_pearson", "cross_entropy", "cube_point", "failure_probability", "fit_mixture", "monte_carlo",
    ),
    "hoopjax.sweeps._sweep": (
        "AXIS", "SENSOR_STREAM", "ChunkInputs", "Criteria", "ShardRunner", "SweepResult", "chunk_inputs",
        "compile_chunk_runner", "failure_margin", "initialize_distributed", "outcome", "sweep",
    ),
    "hoopjax.plants.hoop.distributions": ("Box", "Grid", "Sample", "box"),
}  # fmt: skip

__all__ = sorted(n for names in _EXPORTS.values() for n in names)
__getattr__, __dir__ = lazy_module(__name__, globals(), _EXPORTS, ("defaults",))
