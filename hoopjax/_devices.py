"""CPU devices: XLA runs one CPU device per process unless told, before it starts, to make more."""

from __future__ import annotations

import os
import sys
import warnings

FLAG = "xla_force_host_platform_device_count"
#: More CPU devices than this only slows XLA down (each is a thread pool and a program copy).
MAX_CPU_DEVICES = 256


def backends_started() -> bool:
    """True once JAX has created its backends (XLA_FLAGS is read then, not at import)."""
    try:
        from jax._src import xla_bridge

        return bool(xla_bridge.backends_are_initialized())
    except (ImportError, AttributeError):
        return "jax" in sys.modules


def use_cpu_cores(count: int | None = None) -> int:
    """Split the CPU into ``count`` JAX devices (default: one per core), so that sweeps and
    tuning batches run on every core, as the command line does. Call it before any JAX
    computation; returns the device count asked for.

    A device count already set in ``XLA_FLAGS`` wins (with a warning if it differs), and so
    does a JAX that has already started (a warning says so: restart Python and call this first).
    """
    wanted = (os.cpu_count() or 1) if count is None else count
    if isinstance(wanted, bool) or not isinstance(wanted, int) or not 1 <= wanted <= MAX_CPU_DEVICES:
        raise ValueError(
            f"count must be a whole number of devices between 1 and {MAX_CPU_DEVICES}, got {count!r}"
        )
    if backends_started():
        import jax

        if jax.device_count() != wanted:
            warnings.warn(
                f"JAX has already started with {jax.device_count()} device(s); call use_cpu_cores() "
                "before any JAX computation (restart Python)", stacklevel=2,
            )  # fmt: skip
        return wanted
    flags = os.environ.get("XLA_FLAGS", "")
    if FLAG in flags:
        if count is not None and f"{FLAG}={wanted}" not in flags:
            warnings.warn(f"XLA_FLAGS sets the CPU device count ({flags.strip()!r}); {wanted} is ignored",
                          stacklevel=2)  # fmt: skip
        return wanted
    os.environ["XLA_FLAGS"] = f"{flags} --{FLAG}={wanted}".strip()
    return wanted
