"""The controller as C for a robot's microcontroller, equal to what hoopjax simulates.

:class:`ControllerProgram` is a sampled controller at one control instant with its
parameters made concrete; :func:`generate` translates its jaxpr to C99 (:mod:`._c`:
one C variable per array element, the same operations in the same order);
:func:`compile_library`, :class:`CLibrary` and :class:`CompiledController` bring the C
back into hoopjax to check it, alone and in the loop (docs/export.md).
"""

from hoopjax.export._c import UnsupportedOperation, c_type, literal
from hoopjax.export._compiled import (
    STRICT_FLAGS,
    CLibrary,
    CompiledController,
    compile_c,
    compile_library,
    compiler_version,
    find_compiler,
    relative_difference,
    with_compiled_controller,
)
from hoopjax.export._program import PRECISIONS, ControllerProgram, Parameter
from hoopjax.export._record import control_instants
from hoopjax.export._source import Sources, example_main, generate, macro, test_vectors_csv

__all__ = [
    "PRECISIONS",
    "STRICT_FLAGS",
    "CLibrary",
    "CompiledController",
    "ControllerProgram",
    "Parameter",
    "Sources",
    "UnsupportedOperation",
    "c_type",
    "compile_c",
    "compile_library",
    "compiler_version",
    "control_instants",
    "example_main",
    "find_compiler",
    "generate",
    "literal",
    "macro",
    "relative_difference",
    "test_vectors_csv",
    "with_compiled_controller",
]
