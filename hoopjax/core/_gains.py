"""The gains of the geometric PID, eq. (GeneralPID): one container for every plant's PID.

``tau_u = -I_s (k_p eta_s + k_d v_s + k_I v_I)`` (Madhushani, Maithripala and Berg, Section II);
each plant's PID applies them in its own metric, and its loop linearizes to
``s^3 + k_d s^2 + r k_p s + r k_I`` per rolling axis.
"""

from __future__ import annotations

from hoopjax._paper import PAPER_GAINS
from hoopjax._pytree import pytree_dataclass
from hoopjax._validate import require_positive


@pytree_dataclass
class Gains:
    """PID gains k_p (1/(m s^2)), k_d (1/s), k_I (1/(m s^3)). Default: the paper's (16, 7, 4)."""

    kp: float = PAPER_GAINS[0]
    kd: float = PAPER_GAINS[1]
    ki: float = PAPER_GAINS[2]


def validate_gains(gains: Gains, *, name: str = "gains") -> None:
    """Gains must be finite; k_p, k_d, k_I must be positive for the theorem to apply."""
    for field in ("kp", "kd", "ki"):
        require_positive(f"{name}: {field}", getattr(gains, field))
