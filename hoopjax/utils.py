"""Helpers for code built on hoopjax (tuning, experiments, users' scripts).

``resolve_dtype``: float32 by default, float64 on request (x64 enabled);
``cast_floats``: cast every floating leaf of a pytree; ``stack``: stack
same-structure pytrees along a new leading axis (a batch to vmap over);
``atomic_savez``/``atomic_write_bytes``/``atomic_savefig``: write to a unique
temporary file in the same folder, fsync, then rename, so an interruption
leaves the previous file intact and no temporary file behind.
"""

from hoopjax._io import atomic_savefig, atomic_savez, atomic_write_bytes
from hoopjax._pytree import cast_floats, resolve_dtype, stack

__all__ = ["atomic_savefig", "atomic_savez", "atomic_write_bytes", "cast_floats", "resolve_dtype", "stack"]
