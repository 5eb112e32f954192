"""JAX's persistent compilation cache, on by default for the command line."""

from __future__ import annotations

import os

#: The environment variable that moves the compilation cache.
CACHE_ENV = "HOOPJAX_CACHE_DIR"


def default_cache_dir() -> str:
    """Where compiled programs are kept between runs: $HOOPJAX_CACHE_DIR, else the user's cache
    folder ($XDG_CACHE_HOME or ~/.cache) under hoopjax/jax."""
    if os.environ.get(CACHE_ENV):
        return os.environ[CACHE_ENV]
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "hoopjax", "jax")


def enable_compile_cache(args) -> None:
    """JAX's persistent compilation cache, so that a command run again skips XLA's compile.

    Every program is kept, however quick its compile (the rollouts' are 1-30 s). A cache that
    cannot be used (an unwritable folder) only costs the compile: JAX then warns and goes on.
    """
    if getattr(args, "no_compile_cache", False):
        return
    import jax

    jax.config.update("jax_compilation_cache_dir", default_cache_dir())
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


def add_cache_option(p) -> None:
    p.add_argument(
        "--no-compile-cache", action="store_true",
        help=f"compile afresh, without reading or writing the compilation cache (default: on, in "
        f"${CACHE_ENV} or {default_cache_dir()})",
    )  # fmt: skip
