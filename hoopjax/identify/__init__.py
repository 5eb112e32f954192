"""Identification: a robot's parameters from its logs by multiple shooting through the
simulator, with exact forward-mode Jacobians, standard errors, 95 % intervals and the
parameters the logs cannot separate (docs/identification.md).

    >>> result = identify(system, hoopjax.plants.load("hoop"), [read_log("log.csv")], ["m_a", "I_a"])

The public names load on first use (PEP 562), so that reading :mod:`.defaults` starts no JAX.
"""

from __future__ import annotations

from hoopjax._lazy import lazy_module
from hoopjax.identify.defaults import DEFAULT_MAX_DELAY as DEFAULT_MAX_DELAY
from hoopjax.identify.defaults import DEFAULT_SEGMENT as DEFAULT_SEGMENT
from hoopjax.identify.defaults import DEFAULT_STARTS as DEFAULT_STARTS

_EXPORTS = {
    "hoopjax.identify._fit": ("CONTINUITY_WEIGHT", "LMResult", "ShootingProblem", "levenberg_marquardt"),
    "hoopjax.identify._identify": (
        "IDENTIFIABILITY_TOLERANCE", "Estimate", "Identification", "identify", "log_channels",
        "marginal_information", "prediction_error", "unseen_directions",
    ),
    "hoopjax.identify._parameters": (
        "MOTOR_PARAMETERS", "Parameter", "known_parameters", "resolve_parameters",
    ),
    "hoopjax.identify._segments": ("Segments", "applied_commands", "cut"),
}  # fmt: skip

__all__ = sorted(
    [
        "DEFAULT_MAX_DELAY",
        "DEFAULT_SEGMENT",
        "DEFAULT_STARTS",
        *(n for names in _EXPORTS.values() for n in names),
    ]
)
__getattr__, __dir__ = lazy_module(__name__, globals(), _EXPORTS, ("defaults",))
