"""The C files of an exported controller: header, source, test vectors and a replay example.

The API, for a plant with ``N`` measured values, a reference of ``M`` values and a
scalar command (``real`` is ``double`` or ``float``, by the precision)::

    size_t PREFIX_state_size(void);                 /* bytes of the opaque state */
    void   PREFIX_init(void *state, const real x0[N]);
    real   PREFIX_update(void *state, const real y[N], const real ref[M]);

A plant with a vector command writes it instead: ``void PREFIX_update(void *state,
const real y[N], const real ref[M], real command[K])``. C99, no heap, no globals, no
library beyond ``<math.h>`` and ``<stddef.h>``; the parameters are macros of the header
with their units.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np

from hoopjax.export._c import Emitter, c_type, literal
from hoopjax.export._program import ControllerProgram


@dataclasses.dataclass(frozen=True)
class Sources:
    """The text of the generated files, by file name, and the parameters the C computes with."""

    files: dict
    parameters: tuple = ()

    def write(self, directory) -> list:
        """Write every file into ``directory`` (which must exist); return the paths."""
        from pathlib import Path

        paths = []
        for name, text in self.files.items():
            path = Path(directory) / name
            path.write_text(text)
            paths.append(path)
        return paths


def macro(prefix: str, path: str) -> str:
    """``HOOP_CONTROLLER_GAINS_KP`` for ``gains.kp``; ``..._K_3`` for ``K[3]``."""
    name = path.replace("[", "_").replace("]", "").replace(".", "_")
    return f"{prefix}_{name}".upper()


def generate(program: ControllerProgram, made_by: str, version: str) -> Sources:
    """The header and the source of ``program``'s controller (C99, in its precision)."""
    interface = program.interface
    prefix = interface.prefix
    real = c_type(program.dtype)
    parameters = program.parameters()
    names = [macro(prefix, p.path) for p in parameters]
    if len(set(names)) != len(names):
        raise ValueError(f"two parameters have the same C name among {', '.join(names)}")
    init_jaxpr, update_jaxpr = program.traced()
    n_y, n_ref = len(interface.measurement), len(interface.reference)
    n_state = program.state_length()
    command_shape = program.command_shape()
    n_command = math.prod(command_shape)

    def inputs(emitter: Emitter, *groups):
        return [np.array([emitter.typed(name, real) for name in group], dtype=object) for group in groups]

    def parameter_inputs(emitter: Emitter):
        # The jaxpr takes the parameter leaves in the order of ``parameters`` (arrays flattened).
        out, i = [], 0
        for var in init_jaxpr.jaxpr.invars[:-1]:
            size = int(np.prod(var.aval.shape))
            out.append(np.array([emitter.typed(n, real) for n in names[i : i + size]], dtype=object))
            i += size
        return out

    # init(parameters..., x0) -> state leaves
    init_emitter = Emitter()
    params = parameter_inputs(init_emitter)
    (x0,) = inputs(init_emitter, [f"x0[{i}]" for i in range(n_y)])
    state_out = np.concatenate([np.ravel(o) for o in init_emitter.run(init_jaxpr, [*params, x0])] or [[]])
    # update(parameters..., state, y, ref) -> command, state leaves
    emitter = Emitter()
    params = parameter_inputs(emitter)
    state, y, ref = inputs(
        emitter,
        [f"c[{i}]" for i in range(n_state)],
        [f"y[{i}]" for i in range(n_y)],
        [f"ref[{i}]" for i in range(n_ref)],
    )
    command, *next_state = emitter.run(update_jaxpr, [*params, state, y, ref])
    command = np.ravel(command)
    next_state = np.concatenate([np.ravel(s) for s in next_state] or [[]])

    init_body = init_emitter.statements([str(e) for e in state_out])
    update_body = emitter.statements([*map(str, command), *map(str, next_state)])
    # The outputs are read into locals before the state is written: an output may be an input
    # itself (a state element that only moves, c[1] = c[0]), which a write would overwrite.
    outputs = [*(f"u{i}" for i in range(n_command)), *(f"s{i}" for i in range(n_state))]
    update_body += [
        f"    const {real} {name} = {value};"
        for name, value in zip(outputs, [*map(str, command), *map(str, next_state)], strict=True)
    ]
    init_text = "\n".join(init_body + [str(e) for e in state_out])
    update_text = "\n".join(update_body)
    header = _header(program, made_by, version, parameters, names, init_text + update_text, real, n_state,
                     n_command)  # fmt: skip
    source = [
        _banner(program, made_by, version, f"{prefix}.c"),
        f'#include "{prefix}.h"',
        "",
        "#include <math.h>",
        "",
    ]
    helpers = sorted(
        set(init_emitter.helper_definitions(init_body)) | set(emitter.helper_definitions(update_body))
    )
    if helpers:
        source += ["/* max, min and float-to-integer conversion with XLA's semantics */", *helpers, ""]
    source += [
        f"size_t {prefix}_state_size(void) {{ return {max(n_state, 1)} * sizeof({real}); }}",
        "",
        f"void {prefix}_init(void *state, const {real} x0[{n_y}])",
        "{",
    ]
    if n_state:
        source.append(f"    {real} *c = ({real} *)state;")
    else:
        source.append("    (void)state; /* this controller has no state */")
    if "x0[" not in init_text:
        source.append("    (void)x0; /* this controller's state does not depend on the start */")
    source += init_body
    source += [f"    c[{i}] = {e};" for i, e in enumerate(state_out)]
    source += ["}", ""]
    if command_shape == ():
        source.append(
            f"{real} {prefix}_update(void *state, const {real} y[{n_y}], const {real} ref[{n_ref}])"
        )
    else:
        source.append(
            f"void {prefix}_update(void *state, const {real} y[{n_y}], const {real} ref[{n_ref}], "
            f"{real} command[{n_command}])"
        )
    source.append("{")
    if n_state:
        source.append(f"    {real} *c = ({real} *)state;")
        if "c[" not in update_text:
            source.append("    (void)c;")
    else:
        source.append("    (void)state;")
    for array in ("y", "ref"):
        if f"{array}[" not in update_text:
            source.append(f"    (void){array}; /* this controller does not read it */")
    source += update_body
    source += [f"    c[{i}] = s{i};" for i in range(n_state)]
    if command_shape == ():
        source.append("    return u0;")
    else:
        source += [f"    command[{i}] = u{i};" for i in range(n_command)]
    source += ["}", ""]
    computed = init_text + update_text
    used = tuple(p for p, name in zip(parameters, names, strict=True) if re.search(rf"\b{name}\b", computed))
    return Sources({f"{prefix}.h": header, f"{prefix}.c": "\n".join(source)}, used)


def comment(text: str) -> str:
    """``text`` safe inside a C comment (a ``*/`` in a path would end it)."""
    return str(text).replace("*/", "* /").replace("/*", "/ *")


def _banner(program: ControllerProgram, made_by: str, version: str, file_name: str) -> str:
    interface = program.interface
    return "\n".join(
        [
            f"/* {file_name}: {comment(interface.title)},",
            f" * sampled every {program.period:.9g} s ({1.0 / program.period:.9g} Hz), "
            f"in {c_type(program.dtype)} arithmetic.",
            f" * Generated by hoopjax {comment(version)}: {comment(made_by)}",
            " * Do not edit: regenerate with that command. The computation is hoopjax's own,",
            " * operation for operation (docs/export.md).",
            " */",
        ]
    )


def _header(program, made_by, version, parameters, names, used, real, n_state, n_command) -> str:
    interface = program.interface
    prefix = interface.prefix
    guard = f"{prefix.upper()}_H"
    n_y, n_ref = len(interface.measurement), len(interface.reference)
    lines = [
        _banner(program, made_by, version, f"{prefix}.h"),
        f"#ifndef {guard}",
        f"#define {guard}",
        "",
        "#include <stddef.h>",
        "",
        "#ifdef __cplusplus",
        'extern "C" {',
        "#endif",
        "",
        "/* The controller's parameters, compiled in (SI units). */",
    ]
    for parameter, name in zip(parameters, names, strict=True):
        if not re.search(rf"\b{name}\b", used):
            continue  # not part of the computation (a motor's constants, say)
        note = f"{parameter.unit}: {parameter.meaning}" if parameter.unit else parameter.meaning
        lines.append(
            f"#define {name} {literal(parameter.value, real)} "
            f"/* {comment(parameter.path)}; {comment(note)} */"
        )
    lines += [
        "",
        f"/* Scalars of the controller's state: allocate {real} state[{prefix.upper()}_STATE_LENGTH]. */",
        f"#define {prefix.upper()}_STATE_LENGTH {max(n_state, 1)}",
        "",
        f"/* Bytes of the controller's opaque state ({prefix.upper()}_STATE_LENGTH {real}s). */",
        f"size_t {prefix}_state_size(void);",
        "",
        "/* The state at start, from the measured plant state (the integral starts at zero):",
        *_signal_lines("x0", interface.measurement),
        " */",
        f"void {prefix}_init(void *state, const {real} x0[{n_y}]);",
        "",
        "/* One control instant: the command after the limit, from the measurement and the",
        " * reference; the state advances by one control period, as hoopjax's sampled loop does.",
        *_signal_lines("y", interface.measurement),
        *_signal_lines("ref", interface.reference),
    ]
    if program.command_shape() == ():
        lines += [
            " * Returns the command (N m).",
            " */",
            f"{real} {prefix}_update(void *state, const {real} y[{n_y}], const {real} ref[{n_ref}]);",
        ]
    else:
        lines += [
            f" * Writes the command (N m, {n_command} values) into command.",
            " */",
            f"void {prefix}_update(void *state, const {real} y[{n_y}], const {real} ref[{n_ref}], "
            f"{real} command[{n_command}]);",
        ]
    lines += ["", "#ifdef __cplusplus", "}", "#endif", "", f"#endif /* {guard} */", ""]
    return "\n".join(lines)


def _signal_lines(array: str, signals) -> list[str]:
    return [
        f" *   {array}[{i}]: {comment(f'{s.name} ({s.unit}), {s.meaning}')}" for i, s in enumerate(signals)
    ]


def test_vectors_csv(program: ControllerProgram, t, ys, refs, commands) -> str:
    """The test vectors: per control instant its time, measurement, reference and the command
    hoopjax computed (17 significant digits: float64 reads back exactly)."""
    interface = program.interface
    columns = [
        "t",
        *(f"y_{s.name}" for s in interface.measurement),
        *(f"ref_{s.name}" for s in interface.reference),
    ]
    n_command = math.prod(program.command_shape())
    columns += (
        ["command"]
        if n_command == 1 and program.command_shape() == ()
        else [f"command_{i}" for i in range(n_command)]
    )
    rows = np.column_stack(
        [
            np.asarray(t, float),
            np.asarray(ys, float),
            np.asarray(refs, float),
            np.asarray(commands, float).reshape(len(t), -1),
        ]
    )
    lines = [",".join(columns)]
    lines += [",".join(f"{v:.17g}" for v in row) for row in rows]
    return "\n".join(lines) + "\n"


def example_main(program: ControllerProgram, tolerance: float) -> str:
    """A C program that replays test_vectors.csv through the controller, reports the largest
    difference from hoopjax's commands (exit 1 above ``tolerance``, relative to the largest
    command) and times the update: ns per call on this host, less the same loop's time with an
    empty function called the same way (the loop and the call themselves)."""
    interface = program.interface
    prefix = interface.prefix
    real = c_type(program.dtype)
    n_y, n_ref = len(interface.measurement), len(interface.reference)
    n_command = math.prod(program.command_shape())
    scalar = program.command_shape() == ()
    n_columns = 1 + n_y + n_ref + n_command
    if scalar:
        typedef = f"typedef {real} (*update_function)(void *, const {real} *, const {real} *);"
        empty = (f"static {real} empty_update(void *state, const {real} *y, const {real} *ref)\n{{\n"
                 "    (void)state;\n    (void)ref;\n    return y[0];\n}")  # fmt: skip
        call = "u[0] = update(state, y, ref);"
    else:
        typedef = f"typedef void (*update_function)(void *, const {real} *, const {real} *, {real} *);"
        empty = (f"static void empty_update(void *state, const {real} *y, const {real} *ref, {real} *u)\n{{\n"
                 "    (void)state;\n    (void)ref;\n    u[0] = y[0];\n}")  # fmt: skip
        call = "update(state, y, ref, u);"
    return f"""/* example_main.c: replays test_vectors.csv through {prefix}, compares the commands with
 * hoopjax's and times one update.
 * Build and run:  cc -std=c99 -O2 example_main.c {prefix}.c -lm -o replay && ./replay test_vectors.csv
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "{prefix}.h"

#define COLUMNS {n_columns}
#define N_Y {n_y}
#define N_REF {n_ref}
#define N_COMMAND {n_command}

{typedef}

{empty}

/* Runs every instant from the state after init; writes the commands into commands. */
static void replay(update_function volatile update, const {real} *ys, const {real} *refs, long n,
                   {real} *commands)
{{
    {real} state[{prefix.upper()}_STATE_LENGTH], u[N_COMMAND];
    long k;
    int i;
    {prefix}_init(state, ys);
    for (k = 0; k < n; ++k) {{
        const {real} *y = ys + k * N_Y, *ref = refs + k * N_REF;
        {call}
        for (i = 0; i < N_COMMAND; ++i) {{
            commands[k * N_COMMAND + i] = u[i];
        }}
    }}
}}

/* Seconds per instant of replay with update, over repeats filling at least a fifth of a second. */
static double seconds_per_call(update_function update, const {real} *ys, const {real} *refs, long n,
                               {real} *commands)
{{
    long repeats = 0;
    double seconds;
    clock_t start = clock();
    do {{
        replay(update, ys, refs, n, commands);
        ++repeats;
        seconds = (double)(clock() - start) / CLOCKS_PER_SEC;
    }} while (seconds < 0.2);
    return seconds / (double)(repeats * n);
}}

int main(int argc, char **argv)
{{
    const char *path = argc > 1 ? argv[1] : "test_vectors.csv";
    FILE *file = fopen(path, "r");
    double *rows = NULL, worst = 0.0, largest = 0.0, with_update, with_empty;
    {real} *ys, *refs, *commands;
    long n = 0, capacity = 0, k;
    int c, i;
    if (file == NULL) {{
        fprintf(stderr, "cannot open %s\\n", path);
        return 2;
    }}
    while ((c = fgetc(file)) != '\\n' && c != EOF) {{ /* the header line */
    }}
    for (;;) {{
        double row[COLUMNS];
        for (i = 0; i < COLUMNS; ++i) {{
            if (fscanf(file, i ? ",%lf" : "%lf", &row[i]) != 1) {{
                break;
            }}
        }}
        if (i < COLUMNS) {{
            break;
        }}
        if (n == capacity) {{
            double *grown;
            capacity = capacity ? 2 * capacity : 1024;
            grown = (double *)realloc(rows, (size_t)capacity * COLUMNS * sizeof(double));
            if (grown == NULL) {{
                free(rows);
                fclose(file);
                fprintf(stderr, "out of memory\\n");
                return 2;
            }}
            rows = grown;
        }}
        for (i = 0; i < COLUMNS; ++i) {{
            rows[n * COLUMNS + i] = row[i];
        }}
        ++n;
    }}
    fclose(file);
    if (n == 0) {{
        fprintf(stderr, "no test vectors in %s\\n", path);
        free(rows);
        return 2;
    }}
    ys = ({real} *)malloc((size_t)n * N_Y * sizeof({real}));
    refs = ({real} *)malloc((size_t)n * N_REF * sizeof({real}));
    commands = ({real} *)malloc((size_t)n * N_COMMAND * sizeof({real}));
    if (ys == NULL || refs == NULL || commands == NULL) {{
        fprintf(stderr, "out of memory\\n");
        return 2;
    }}
    for (k = 0; k < n; ++k) {{
        for (i = 0; i < N_Y; ++i) {{
            ys[k * N_Y + i] = ({real})rows[k * COLUMNS + 1 + i];
        }}
        for (i = 0; i < N_REF; ++i) {{
            refs[k * N_REF + i] = ({real})rows[k * COLUMNS + 1 + N_Y + i];
        }}
    }}
    replay({prefix}_update, ys, refs, n, commands);
    for (k = 0; k < n; ++k) {{
        for (i = 0; i < N_COMMAND; ++i) {{
            double expected = rows[k * COLUMNS + 1 + N_Y + N_REF + i];
            double difference = fabs((double)commands[k * N_COMMAND + i] - expected);
            worst = difference > worst ? difference : worst;
            largest = fabs(expected) > largest ? fabs(expected) : largest;
        }}
    }}
    with_update = seconds_per_call({prefix}_update, ys, refs, n, commands);
    with_empty = seconds_per_call(empty_update, ys, refs, n, commands);
    printf("%ld updates; largest difference %.3g N m (%.3g of the largest command, %.3g N m); "
           "%.1f ns per update (%.1f ns a call to an empty function, the loop included)\\n",
           n, worst, largest > 0.0 ? worst / largest : worst, largest, 1e9 * (with_update - with_empty),
           1e9 * with_empty);
    free(rows);
    free(ys);
    free(refs);
    free(commands);
    return worst <= {tolerance:g} * (largest > 0.0 ? largest : 1.0) ? 0 : 1;
}}
"""
