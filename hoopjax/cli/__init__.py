"""The ``hoopjax`` command line: one module per command (``_simulate``, ``_sweep``, ...),
shared argument groups (problem, hardware, devices, outputs) and one registry
(:mod:`._registry`) that the tuning package's commands join through an entry point."""

from __future__ import annotations

from hoopjax.cli._errors import EXIT_INTERRUPTED, EXIT_USAGE, UsageError
from hoopjax.cli._main import build_parser, console_main, main

__all__ = ["EXIT_INTERRUPTED", "EXIT_USAGE", "UsageError", "build_parser", "console_main", "main"]
