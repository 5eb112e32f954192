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

import numpy as np

from hoopjax.export._c import Emitter, c_type, literal
from hoopjax.export._program import ControllerProgram


@dataclasses.dataclass(frozen=True)
class Sources:
    """The text of the generated files, by file name."""

    files: dict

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
    used = "\n".join(init_body + update_body + [str(e) for e in (*state_out, *command, *next_state)])
    header = _header(program, made_by, version, parameters, names, used, real, n_state, n_command)
    source = [
        _banner(program, made_by, version, f"{prefix}.c"),
        f'#include "{prefix}.h"',
        "",
        "#include <math.h>",
        "",
    ]
    helpers = sorted(set(init_emitter.helper_definitions()) | set(emitter.helper_definitions()))
    if helpers:
        source += ["/* max and min that propagate NaN, as XLA's */", *helpers, ""]
    source += [
        f"size_t {prefix}_state_size(void) {{ return {n_state} * sizeof({real}); }}",
        "",
        f"void {prefix}_init(void *state, const {real} x0[{n_y}])",
        "{",
        f"    {real} *c = ({real} *)state;",
    ]
    if "x0[" not in "\n".join(init_body + [str(e) for e in state_out]):
        source.append("    (void)x0; /* this controller's state does not depend on the start */")
    source += init_body
    source += [f"    c[{i}] = {e};" for i, e in enumerate(state_out)]
    source += ["}", ""]
    update_state_used = "c[" in "\n".join(update_body + [str(e) for e in (*command, *next_state)]) or n_state
    if command_shape == ():
        source.append(
            f"{real} {prefix}_update(void *state, const {real} y[{n_y}], const {real} ref[{n_ref}])"
        )
    else:
        source.append(
            f"void {prefix}_update(void *state, const {real} y[{n_y}], const {real} ref[{n_ref}], "
            f"{real} command[{n_command}])"
        )
    source += ["{", f"    {real} *c = ({real} *)state;"]
    if not update_state_used:
        source.append("    (void)c;")
    source += update_body
    # Every new state element is computed before the state is written (they read c[]).
    source += [f"    c[{i}] = {e};" for i, e in enumerate(next_state)]
    if command_shape == ():
        source.append(f"    return {command[0]};")
    else:
        source += [f"    command[{i}] = {e};" for i, e in enumerate(command)]
    source += ["}", ""]
    return Sources({f"{prefix}.h": header, f"{prefix}.c": "\n".join(source)})


def _banner(program: ControllerProgram, made_by: str, version: str, file_name: str) -> str:
    interface = program.interface
    return "\n".join(
        [
            f"/* {file_name}: {interface.title},",
            f" * sampled every {program.period:g} s ({1.0 / program.period:g} Hz), "
            f"in {c_type(program.dtype)} arithmetic.",
            f" * Generated by hoopjax {version}: {made_by}",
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
        if name not in used:
            continue
        note = f"{parameter.unit}: {parameter.meaning}" if parameter.unit else parameter.meaning
        lines.append(f"#define {name} {literal(parameter.value, real)} /* {parameter.path}; {note} */")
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
    return [f" *   {array}[{i}]: {s.name} ({s.unit}), {s.meaning}" for i, s in enumerate(signals)]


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
    command) and times the update (ns per call on this host)."""
    interface = program.interface
    prefix = interface.prefix
    real = c_type(program.dtype)
    n_y, n_ref = len(interface.measurement), len(interface.reference)
    n_command = math.prod(program.command_shape())
    scalar = program.command_shape() == ()
    n_columns = 1 + n_y + n_ref + n_command
    call = f"u[0] = {prefix}_update(state, y, ref);" if scalar else f"{prefix}_update(state, y, ref, u);"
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

/* Replays every row from the state after init; returns the largest |command - expected|. */
static double replay(const double *rows, long n, double *largest, volatile {real} *sink)
{{
    {real} state[{prefix.upper()}_STATE_LENGTH], y[{n_y}], ref[{n_ref}], u[{n_command}];
    double worst = 0.0;
    long k;
    int i;
    for (k = 0; k < n; ++k) {{
        const double *row = rows + k * COLUMNS;
        for (i = 0; i < {n_y}; ++i) {{
            y[i] = ({real})row[1 + i];
        }}
        for (i = 0; i < {n_ref}; ++i) {{
            ref[i] = ({real})row[1 + {n_y} + i];
        }}
        if (k == 0) {{
            {prefix}_init(state, y);
        }}
        {call}
        for (i = 0; i < {n_command}; ++i) {{
            double expected = row[1 + {n_y} + {n_ref} + i];
            double difference = fabs((double)u[i] - expected);
            worst = difference > worst ? difference : worst;
            *largest = fabs(expected) > *largest ? fabs(expected) : *largest;
            *sink = u[i];
        }}
    }}
    return worst;
}}

int main(int argc, char **argv)
{{
    const char *path = argc > 1 ? argv[1] : "test_vectors.csv";
    FILE *file = fopen(path, "r");
    double *rows = NULL, worst, largest = 0.0, seconds;
    volatile {real} sink = 0;
    long n = 0, capacity = 0, repeats = 0;
    int c, i;
    clock_t start;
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
    worst = replay(rows, n, &largest, &sink);
    start = clock();
    do {{ /* time the update: replay until a fifth of a second has passed */
        double unused = 0.0;
        replay(rows, n, &unused, &sink);
        ++repeats;
        seconds = (double)(clock() - start) / CLOCKS_PER_SEC;
    }} while (seconds < 0.2);
    printf("%ld updates; largest difference %.3g N m (%.3g of the largest command, %.3g N m); "
           "%.1f ns per update\\n",
           n, worst, largest > 0.0 ? worst / largest : worst, largest, 1e9 * seconds / (double)(repeats * n));
    free(rows);
    return worst <= {tolerance:g} * (largest > 0.0 ? largest : 1.0) ? 0 : 1;
}}
"""
