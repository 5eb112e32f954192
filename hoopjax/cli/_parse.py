"""Numbers, gains and ``name=value`` lists from the command line, checked in one place."""

from __future__ import annotations

import argparse
import math

from hoopjax._paper import PAPER_GAINS
from hoopjax.cli._errors import UsageError

#: The paper's gains as the command line writes them.
GAINS_TEXT = ",".join(f"{k:g}" for k in PAPER_GAINS)


def parse_floats(text: str, count: int, what: str) -> list[float]:
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != count:
        raise UsageError(f"{what} needs {count} comma-separated numbers, got {text!r}")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise UsageError(f"{what} needs {count} comma-separated numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise UsageError(f"{what} must be finite, got {text!r}")
    return values


def parse_gains(text: str):
    from hoopjax.control import Gains

    kp, kd, ki = parse_floats(text, 3, "--gains kp,kd,ki")
    return Gains(kp=kp, kd=kd, ki=ki)


def parse_pairs(text: str | None, flag: str, known) -> dict:
    """``name=value,name=value`` into a dict of floats (names from ``known``)."""
    if not text:
        return {}
    values = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise UsageError(f"{flag} takes name=value pairs separated by commas, got {item!r}")
        if key not in known:
            raise UsageError(f"{flag}: unknown parameter {key!r}; known: {', '.join(known)}")
        if key in values:
            raise UsageError(f"{flag}: {key} is given twice ({text!r})")
        try:
            values[key] = float(value)
        except ValueError:
            raise UsageError(f"{flag}: {key} needs a number, got {value.strip()!r}") from None
        if not math.isfinite(values[key]):
            raise UsageError(f"{flag}: {key} must be finite, got {value.strip()!r}")
    return values


def parse_plant(text: str | None, defaults) -> dict:
    """``--plant``'s ``name=value`` list, the names from the plant's ``defaults.PARAMETER_UNITS``."""
    return parse_pairs(text, "--plant", tuple(defaults.PARAMETER_UNITS))


#: Seeds are 64-bit (JAX's keys) and counts index int32 arrays.
SEED_BOUND = 2**63
COUNT_BOUND = 2**31


def _whole_number(text: str, low: int, high: int, what: str) -> int:
    """``text`` as a whole number in [low, high), or argparse's one-line error naming ``what``."""
    try:
        value = int(text)
    except ValueError:
        value = None
    if value is None or not low <= value < high:
        raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}")
    return value


def seed_value(text: str) -> int:
    """An argparse ``type``: a seed, a whole number in [0, 2^63)."""
    return _whole_number(text, 0, SEED_BOUND, "a whole number in [0, 2^63)")


def count_value(text: str) -> int:
    """An argparse ``type``: a count of rollouts, steps or iterations, a whole number in [1, 2^31)."""
    return _whole_number(text, 1, COUNT_BOUND, "a positive integer below 2^31")
