"""How the command line fails: one line on stderr, exit status 2 for bad input."""

from __future__ import annotations

import argparse
import re
import sys

EXIT_USAGE = 2
#: The exit status of a command stopped by Ctrl-C (128 + SIGINT), as a shell reports it.
EXIT_INTERRUPTED = 130


class UsageError(Exception):
    """Bad command-line input: reported as one line, exit status 2."""

    def __init__(self, message: str, prog: str | None = None):
        super().__init__(message)
        self.prog = prog


class Parser(argparse.ArgumentParser):
    """One-line errors, and no abbreviated flags: ``--n`` is never taken for ``--noise``."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message):  # one line, not usage + message
        # "argument --seed: must be ..." (a type's check) reads as "--seed must be ...".
        message = re.sub(r"^argument (--[\w-]+): (must|needs) ", r"\1 \2 ", message)
        if "expected one argument" in message:
            message += " (for a value that starts with '-', write --flag=VALUE, e.g. --gains=-16,7,4)"
        raise UsageError(message, prog=self.prog)


def warn(message: str) -> None:
    """One warning line on stderr."""
    print(f"hoopjax: warning: {message}", file=sys.stderr)
