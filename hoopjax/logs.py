"""A robot's logs: a table of a time column and named signal columns, as CSV or .npz.

The format (docs/identification.md): a header naming the columns, then one row per sample;
``t`` (s) strictly increasing; a command column (``tau``, N m, a torque command); any of the
plant's measured channels (for the hoop ``o`` (m), ``theta_a`` (rad), ``omega``, ``omega_a``
(rad/s)). Each command is held from its row to the next (zero-order hold); rows need not be
equally spaced. An .npz holds the same columns as 1-D arrays of one length. JAX-free.
"""

from __future__ import annotations

import csv
import io
import math
import pathlib
from typing import NamedTuple

import numpy as np

#: The time column.
TIME = "t"


class Log(NamedTuple):
    """``t`` (s) and every other column by name (numpy arrays of one length)."""

    t: np.ndarray
    columns: dict
    source: str

    def __len__(self) -> int:
        return int(self.t.shape[0])


def _columns_of_csv(path: pathlib.Path) -> tuple[dict, list]:
    try:
        with path.open(newline="", encoding="utf-8") as f:
            rows = [row for row in csv.reader(f) if row and not row[0].lstrip().startswith("#")]
    except UnicodeDecodeError:
        raise ValueError(f"log {str(path)!r} is not UTF-8 text") from None
    if not rows:
        raise ValueError(f"log {str(path)!r} is empty: it needs a header and rows")
    header = [name.strip() for name in rows[0]]
    values = []
    for line, row in enumerate(rows[1:], start=1):  # rows count from the first after the header
        if len(row) != len(header):
            raise ValueError(f"log {str(path)!r}, row {line}: {len(row)} values for {len(header)} columns")
        try:
            values.append([float(v) for v in row])
        except ValueError:
            raise ValueError(f"log {str(path)!r}, row {line}: not all numbers ({','.join(row)!r})") from None
    table = np.asarray(values, float).reshape(len(values), len(header))
    return {name: table[:, j] for j, name in enumerate(header)}, header


def read_log(path) -> Log:
    """The log at ``path`` (.csv or .npz), checked: ValueError naming the file and what is wrong."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise ValueError(f"log {str(path)!r} is not a file")
    if path.suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as data:
                header = list(data.files)
                columns = {name: np.asarray(data[name], float) for name in header}
        except (OSError, ValueError) as exc:
            raise ValueError(f"log {str(path)!r} is not a readable .npz of numeric columns ({exc})") from None
        for name, column in columns.items():
            if column.ndim != 1:
                raise ValueError(f"log {str(path)!r}: column {name!r} is not 1-D (shape {column.shape})")
    else:
        columns, header = _columns_of_csv(path)
    if len(set(header)) != len(header):
        raise ValueError(f"log {str(path)!r}: a column is named twice ({', '.join(header)})")
    if TIME not in columns:
        raise ValueError(f"log {str(path)!r} has no time column {TIME!r} (columns: {', '.join(header)})")
    lengths = {column.shape[0] for column in columns.values()}
    if len(lengths) != 1:
        raise ValueError(f"log {str(path)!r}: the columns differ in length")
    t = columns.pop(TIME)
    if t.shape[0] < 2:
        raise ValueError(f"log {str(path)!r} needs at least 2 rows, got {t.shape[0]}")
    for name, column in ((TIME, t), *columns.items()):
        bad = np.nonzero(~np.isfinite(column))[0]
        if bad.size:
            raise ValueError(f"log {str(path)!r}: column {name!r} is not finite at row {int(bad[0]) + 1}")
    steps = np.diff(t)
    if np.any(steps <= 0):
        i = int(np.nonzero(steps <= 0)[0][0])
        raise ValueError(
            f"log {str(path)!r}: t must be strictly increasing (row {i + 2}: {t[i + 1]:g} after {t[i]:g})"
        )
    return Log(t=t, columns=columns, source=str(path))


def check_columns(log: Log, channels, commands) -> tuple[str, ...]:
    """The command columns of ``log``, in the order of ``commands`` (the plant's: the hoop's
    ``tau``, the sphere's ``tau_1, tau_2, tau_3``); ValueError unless it has every one of them and
    every other column is one of the plant's measured ``channels``."""
    if "voltage" in log.columns:
        raise ValueError(
            f"log {log.source!r}: a voltage column needs a voltage-driven motor model, which hoopjax does "
            "not have (its DC motor is torque-commanded): log the torque command as tau (N m)"
        )
    missing = [name for name in commands if name not in log.columns]
    if missing:
        raise ValueError(f"log {log.source!r} needs the command column{'s' * (len(commands) > 1)} "
                         f"{', '.join(commands)}; {', '.join(missing)} missing")  # fmt: skip
    unknown = [name for name in log.columns if name not in commands and name not in channels]
    if unknown:
        raise ValueError(
            f"log {log.source!r}: unknown column {unknown[0]!r}; known: {TIME}, {', '.join(commands)}"
            + "".join(f", {c}" for c in channels)
        )
    return tuple(commands)


def check_ranges(log: Log, limits: dict) -> None:
    """ValueError naming the column and row of the first value whose magnitude exceeds its
    ``limits`` entry (a plant's ``LOG_LIMITS``: far beyond anything its robot can do, so a wrong
    unit or a corrupt row rather than a measurement)."""
    for name, column in log.columns.items():
        if name not in limits:
            continue
        bad = np.nonzero(np.abs(column) > limits[name])[0]
        if bad.size:
            i = int(bad[0])
            raise ValueError(
                f"log {log.source!r}: column {name!r} is {column[i]:g} at row {i + 1}, beyond the "
                f"{limits[name]:g} no such robot reaches (a wrong unit?)"
            )


def write_log(path, t, columns: dict, comment: str | None = None) -> None:
    """A log as CSV (``#`` comment line first, if given), every value at full precision, written
    atomically (a reader sees the old file or the new one)."""
    from hoopjax._io import atomic_write_bytes

    names = [TIME, *columns]
    table = np.column_stack([np.asarray(t, float), *(np.asarray(v, float) for v in columns.values())])
    text = io.StringIO(newline="")
    if comment:
        text.write(f"# {comment}\n")
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(names)
    writer.writerows([[repr(float(v)) if math.isfinite(v) else "nan" for v in row] for row in table])
    atomic_write_bytes(pathlib.Path(path), text.getvalue().encode("utf-8"))
