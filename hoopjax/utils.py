"""Helpers for code built on hoopjax (tuning, experiments, users' scripts).

``resolve_dtype``: float32 by default, float64 on request (x64 enabled);
``cast_floats``: cast every floating leaf of a pytree; ``stack``: stack
same-structure pytrees along a new leading axis (a batch to vmap over);
``atomic_savez``/``atomic_write_bytes``: write to a temporary file in the same
folder, then rename, so an interruption leaves the previous file intact.
"""

from hoopjax._io import atomic_savez, atomic_write_bytes
from hoopjax._pytree import cast_floats, resolve_dtype, stack

__all__ = ["atomic_savez", "atomic_write_bytes", "cast_floats", "resolve_dtype", "stack"]
