"""Atomic file writes: an interruption leaves the previous file intact and no temporary behind.

Each file is written to a unique temporary name in its own folder, flushed and
fsynced, then renamed over the target (a rename within one file system is
atomic on POSIX).
"""

from __future__ import annotations

import contextlib
import io
import os
import pathlib
import tempfile

import numpy as np


def atomic_write_bytes(path, data: bytes) -> None:
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_savez(path, **arrays) -> None:
    """``np.savez`` of ``arrays``, written atomically to ``path``."""
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    atomic_write_bytes(path, buffer.getvalue())


def atomic_savefig(fig, path, **kwargs) -> None:
    """``fig.savefig`` to ``path`` (format from its suffix), written atomically."""
    path = pathlib.Path(path)
    buffer = io.BytesIO()
    fig.savefig(buffer, format=path.suffix.lstrip(".") or "png", **kwargs)
    atomic_write_bytes(path, buffer.getvalue())
