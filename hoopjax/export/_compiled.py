"""Exported C back in hoopjax: compiled, loaded with ctypes, and run in the loop.

:func:`compile_library` builds the generated source as a shared library with the strict
flags the tests use; :class:`CLibrary` calls it from Python; :class:`CompiledController`
is an :class:`~hoopjax.core.AbstractController` whose every control instant calls the C
(through :func:`jax.pure_callback`), so hoopjax's own plant, actuator, sensors and
delay line run around the generated code.
"""

from __future__ import annotations

import ctypes
import dataclasses
import shutil
import subprocess
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from hoopjax._pytree import pytree_dataclass, static_field
from hoopjax.core import AbstractController, AbstractPlant, ClosedLoop
from hoopjax.export._program import ControllerProgram

#: The flags the generated C must compile under without a warning.
STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror")


def find_compiler(preferred: str | None = None) -> str | None:
    """The C compiler to use: ``preferred``, else ``cc``, ``gcc`` or ``clang`` on the PATH."""
    for name in [preferred] if preferred else ["cc", "gcc", "clang"]:
        if name and shutil.which(name):
            return name
    return None


def compiler_version(compiler: str) -> str:
    """The compiler's first ``--version`` line (``cc (Debian 12.2.0-14) 12.2.0``), else its name."""
    try:
        result = subprocess.run(
            [compiler, "--version"], capture_output=True, text=True, check=False, timeout=30
        )
    except (OSError, subprocess.TimeoutExpired):
        return compiler
    lines = result.stdout.strip().splitlines()
    return lines[0] if result.returncode == 0 and lines else compiler


def compile_library(source: Path, output: Path, compiler: str | None = None, flags=("-O2",)) -> Path:
    """``source`` (a generated ``.c``) compiled into the shared library ``output`` with
    :data:`STRICT_FLAGS`; RuntimeError with the compiler's first message line on failure."""
    return compile_c([source], output, compiler, (*flags, "-shared", "-fPIC"))


def compile_c(sources, output: Path, compiler: str | None = None, flags=("-O2",)) -> Path:
    """``sources`` (C files) compiled and linked into ``output`` with :data:`STRICT_FLAGS` and
    ``flags``: a warning is an error; RuntimeError with the compiler's first message line."""
    sources, output = [Path(s) for s in sources], Path(output)
    cc = find_compiler(compiler)
    if cc is None:
        raise RuntimeError("no C compiler found (cc, gcc or clang)")
    command = [cc, *STRICT_FLAGS, *flags, *map(str, sources), "-o", str(output), "-lm"]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        first = (result.stderr.strip().splitlines() or ["(no message)"])[0]
        raise RuntimeError(f"{cc} failed on {', '.join(s.name for s in sources)}: {first}")
    return output


@dataclasses.dataclass(eq=False)
class CLibrary:
    """A compiled controller: ``init`` and ``update`` callable from Python.

    Hashable by identity, so it can sit in a controller's static fields.
    """

    path: Path
    prefix: str
    precision: str
    n_measured: int
    n_reference: int
    command_shape: tuple

    def __post_init__(self):
        self._lib = ctypes.CDLL(str(self.path))
        self._real = ctypes.c_double if self.precision == "float64" else ctypes.c_float
        pointer = ctypes.POINTER(self._real)
        self._state_size = getattr(self._lib, f"{self.prefix}_state_size")
        self._state_size.restype = ctypes.c_size_t
        self._init = getattr(self._lib, f"{self.prefix}_init")
        self._init.argtypes = [ctypes.c_void_p, pointer]
        self._init.restype = None
        self._update = getattr(self._lib, f"{self.prefix}_update")
        if self.command_shape == ():
            self._update.argtypes = [ctypes.c_void_p, pointer, pointer]
            self._update.restype = self._real
        else:
            self._update.argtypes = [ctypes.c_void_p, pointer, pointer, pointer]
            self._update.restype = None

    @classmethod
    def for_program(cls, program: ControllerProgram, path: Path) -> CLibrary:
        return cls(
            path=Path(path),
            prefix=program.interface.prefix,
            precision=program.precision,
            n_measured=len(program.interface.measurement),
            n_reference=len(program.interface.reference),
            command_shape=program.command_shape(),
        )

    @property
    def dtype(self):
        return np.dtype(self.precision)

    @property
    def state_length(self) -> int:
        return int(self._state_size()) // np.dtype(self.dtype).itemsize

    def _array(self, values, n):
        array = np.ascontiguousarray(np.asarray(values, self.dtype).reshape(n))
        return array, array.ctypes.data_as(ctypes.POINTER(self._real))

    def init(self, y0) -> np.ndarray:
        """The controller's state after ``init`` from the measured start ``y0``."""
        state = np.zeros(max(self.state_length, 1), self.dtype)
        _, y = self._array(y0, self.n_measured)
        self._init(state.ctypes.data_as(ctypes.c_void_p), y)
        return state

    def update(self, state: np.ndarray, y, ref) -> np.ndarray:
        """The command of one update; ``state`` (from :meth:`init`) advances in place."""
        _, y_ptr = self._array(y, self.n_measured)
        _, ref_ptr = self._array(ref, self.n_reference)
        handle = state.ctypes.data_as(ctypes.c_void_p)
        if self.command_shape == ():
            return np.asarray(self._update(handle, y_ptr, ref_ptr), self.dtype)
        command = np.zeros(self.command_shape, self.dtype)
        self._update(handle, y_ptr, ref_ptr, command.ctypes.data_as(ctypes.POINTER(self._real)))
        return command

    def replay(self, y0, ys, refs) -> np.ndarray:
        """The commands over a sequence of measurements and references, from ``init(y0)``."""
        state = self.init(y0)
        return np.stack([self.update(state, y, ref) for y, ref in zip(ys, refs, strict=True)])

    def step(self, state, y, ref):
        """Pure form for a callback: ``(command, next state)``, the given state left alone."""
        state = np.array(state, self.dtype, copy=True)
        command = self.update(state, y, ref)
        return command, state


@pytree_dataclass
class CompiledController(AbstractController):
    """A controller whose every control instant runs the compiled C (host callback).

    ``plant``: the plant, for the measured start its ``init`` passes to the C. The C
    advances its own state, so :meth:`discrete_update` takes the state it returned.
    """

    plant: AbstractPlant
    library: CLibrary = static_field(default=None)

    def _flat(self, tree):
        return jnp.stack([jnp.asarray(leaf, self.library.dtype) for leaf in jax.tree_util.tree_leaves(tree)])

    def init(self, x0):
        y0 = self._flat(self.plant.initial_state(x0))
        shape = jax.ShapeDtypeStruct((max(self.library.state_length, 1),), self.library.dtype)
        return jax.pure_callback(lambda y: self.library.init(y), shape, y0)

    def evaluate(self, state, y, ref):
        dtype = self.library.dtype
        shapes = (
            jax.ShapeDtypeStruct(self.library.command_shape, dtype),
            jax.ShapeDtypeStruct(state.shape, dtype),
        )
        command, next_state = jax.pure_callback(
            lambda s, yy, rr: self.library.step(s, yy, rr), shapes, state, self._flat(y), self._flat(ref)
        )
        return command, next_state

    def discrete_update(self, state, state_dot, period):
        del state, period
        return state_dot  # the C's next state

    def validate(self, name: str = "controller") -> None:
        del name
        if not isinstance(self.library, CLibrary):
            raise ValueError("CompiledController needs a CLibrary")


def relative_difference(actual, expected) -> float:
    """max |actual - expected| / max |expected| (0 for two zero sequences)."""
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    scale = float(np.max(np.abs(expected))) if expected.size else 0.0
    worst = float(np.max(np.abs(actual - expected))) if expected.size else 0.0
    return worst / scale if scale > 0 else worst


def with_compiled_controller(system: ClosedLoop, library: CLibrary) -> ClosedLoop:
    """``system`` with its controller replaced by the compiled one; the actuator's command limit,
    which the C applies, taken out of the actuator so that it is applied once."""
    return dataclasses.replace(
        system,
        controller=CompiledController(plant=system.plant, library=library),
        actuator=system.actuator.without_limit(),
    )
