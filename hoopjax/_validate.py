"""Boundary checks shared by every public entry point (ValueError, precise message)."""

from __future__ import annotations

import numpy as np

from hoopjax._pytree import is_concrete


def describe(value: np.ndarray) -> str:
    if value.ndim == 0:
        return f"{float(value):g}"
    return f"values in [{np.nanmin(value):g}, {np.nanmax(value):g}] ({value.size} of them)"


def require_finite(name: str, value) -> np.ndarray | None:
    """The value as a float array, or ValueError if any element is NaN or infinite.

    Returns None (and checks nothing) for traced values.
    """
    if isinstance(value, (str, bytes, list, tuple, dict)):  # "16" would convert, and JAX would not
        raise ValueError(f"{name} must be a number or an array, got the {type(value).__name__} {value!r}")
    if not is_concrete(value):
        return None
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or an array, got {value!r}") from None
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite, got {describe(array)}")
    return array


def require_positive(name: str, value) -> np.ndarray | None:
    """As :func:`require_finite`, and every element must be > 0."""
    array = require_finite(name, value)
    if array is not None and not np.all(array > 0):
        raise ValueError(f"{name} must be positive, got {describe(array)}")
    return array


def require_memory(need_bytes: float, what: str, advice: str) -> None:
    """Refuse, before allocating, work whose results need more than half the machine's memory
    (the message gives the estimate; nothing is checked where the memory size is unknown)."""
    import os

    try:
        have = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return
    if need_bytes > have / 2:
        raise ValueError(
            f"{what} needs about {need_bytes / 2**30:.1f} GiB, more than half of this machine's "
            f"{have / 2**30:.0f} GiB: {advice}"
        )
