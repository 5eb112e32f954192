"""The output argument group's checks: every file or folder a command writes is checked
before any work, never names one of its inputs, and is written atomically."""

from __future__ import annotations

import os
import pathlib

from hoopjax.cli._errors import UsageError

#: (flag, attribute) of every file a command reads, and of every file or folder it writes.
INPUT_FLAGS = (
    ("--robot", "robot"),
    ("--motor", "motor"),
    ("RUN.npz", "run_file"),
    ("--commands", "commands"),
)
OUTPUT_FLAGS = (("--out", "out"), ("--json", "json"))


def refuse_outputs_that_are_inputs(args) -> None:
    """An output that names an input (``simulate --robot r.npz --out r.npz``) would destroy it:
    refused before any work."""
    inputs = {}
    for flag, attribute in INPUT_FLAGS:
        value = getattr(args, attribute, None)
        if isinstance(value, str) and value:
            inputs[os.path.realpath(value)] = flag
    for flag, attribute in OUTPUT_FLAGS:
        value = getattr(args, attribute, None)
        if not isinstance(value, str) or not value:
            continue
        real = os.path.realpath(value)
        if real in inputs:
            raise UsageError(
                f"{flag} {value!r} is also the input {inputs[real]}: writing it would destroy it"
            )


def _writable_dir(path: pathlib.Path) -> bool:
    """Whether files can be created in ``path`` (an existing directory)."""
    import os

    return os.access(path, os.W_OK | os.X_OK)


def output_file(text: str, flag: str = "--out", suffix: str | None = None) -> pathlib.Path:
    """The path of an output file, checked before any work: not empty, not a directory, and in
    a directory that exists or can be created (nothing is created here)."""
    if not text or not text.strip():
        raise UsageError(f"{flag} needs a file name, got {text!r}")
    path = pathlib.Path(text)
    if suffix is not None and path.suffix != suffix:
        raise UsageError(f"{flag} must name a {suffix} file, got {text!r}")
    if path.is_dir():
        raise UsageError(f"{flag} {text!r} is a directory, not a file")
    _ensure_dir(path.parent, flag, text)
    return path


def output_dir(text: str, flag: str = "--out") -> pathlib.Path:
    """The path of an output directory, checked before any work (nothing is created here)."""
    if not text or not text.strip():
        raise UsageError(f"{flag} needs a directory name, got {text!r}")
    path = pathlib.Path(text)
    if path.exists() and not path.is_dir():
        raise UsageError(f"{flag} must be a directory, got the file {text!r}")
    _ensure_dir(path, flag, text)
    return path


def _ensure_dir(path: pathlib.Path, flag: str, text: str) -> None:
    """The nearest existing ancestor of ``path`` (itself included) is a writable directory."""
    for parent in (path, *path.parents):
        if parent.exists():
            if not parent.is_dir():
                raise UsageError(f"{flag} {text!r}: {str(parent)!r} is a file, not a directory")
            if not _writable_dir(parent):
                raise UsageError(f"{flag} {text!r}: cannot write in {str(parent)!r}")
            return


def atomic_write(path: pathlib.Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (the old file or the new one, never half of either)."""
    from hoopjax._io import atomic_write_bytes

    atomic_write_bytes(path, data)
