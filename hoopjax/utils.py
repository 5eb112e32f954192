"""Helpers for code built on hoopjax (tuning, experiments, users' scripts).

``resolve_dtype``: float32 by default, float64 on request (x64 enabled);
``cast_floats``: cast every floating leaf of a pytree; ``stack``: stack
same-structure pytrees along a new leading axis (a batch to vmap over);
``atomic_savez``/``atomic_write_bytes``/``atomic_savefig``: write to a unique
temporary file in the same folder, fsync, then rename, so an interruption
leaves the previous file intact and no temporary file behind; ``ResultFiles``:
several files committed as a whole (a kill leaves the previous result or the new one);
``read_npz``: every array of an ``.npz`` file, with a short reason when it is damaged;
``batch``: a pytree batched over the leaves you name, the rest repeated (vmap it with no
``in_axes`` tree); ``use_cpu_cores``: one JAX device per CPU core, before JAX starts;
``rounded``: floats of a JSON-ready value rounded to 6 significant digits; ``finite_or_none``: its
non-finite floats as None (valid JSON).
"""

from hoopjax._devices import use_cpu_cores
from hoopjax._io import (
    ResultFiles,
    atomic_savefig,
    atomic_savez,
    atomic_write_bytes,
    finite_or_none,
    read_npz,
    rounded,
)
from hoopjax._pytree import batch, cast_floats, resolve_dtype, stack

__all__ = [
    "ResultFiles",
    "atomic_savefig",
    "atomic_savez",
    "atomic_write_bytes",
    "batch",
    "cast_floats",
    "finite_or_none",
    "read_npz",
    "resolve_dtype",
    "rounded",
    "stack",
    "use_cpu_cores",
]
