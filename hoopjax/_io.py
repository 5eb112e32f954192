"""Atomic file writes: a crash or interruption leaves the previous file intact."""

from __future__ import annotations

import pathlib

import numpy as np


def atomic_write_bytes(path, data: bytes) -> None:
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    tmp.replace(path)


def atomic_savez(path, **arrays) -> None:
    """``np.savez`` to a temporary name in the same folder, then rename over ``path``."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")  # savez appends .npz to names without it
    np.savez(tmp, **arrays)
    tmp.replace(path)
