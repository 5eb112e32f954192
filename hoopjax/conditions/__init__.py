"""The paper's gain conditions (kICond), (kpCond) and their default constants (the hoop's,
:mod:`hoopjax.plants.hoop.conditions`)."""

from hoopjax.plants.hoop.conditions import (
    DEFAULT_KX,
    Bounds,
    Constants,
    bounds,
    default_constants,
    k1_bound,
    k2_bound,
    ki_upper_bound,
    kp_lower_bounds,
)

__all__ = [
    "DEFAULT_KX",
    "Bounds",
    "Constants",
    "bounds",
    "default_constants",
    "k1_bound",
    "k2_bound",
    "ki_upper_bound",
    "kp_lower_bounds",
]
