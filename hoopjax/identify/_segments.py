r"""Logs cut into the segments of multiple shooting, padded to one length so that they vmap.

A log of rows ``0..n-1`` is cut at rows ``0, m, 2m, ...``: segment ``s`` spans rows
``a_s..b_s`` (``b_s = a_{s+1}``, the last ends at ``n-1``), the ``b_s - a_s`` intervals between
them, each under its held command. Each row's measurement is counted once: by the segment it
starts, or by the log's last segment for the last row. A delay of ``d`` rows applies the
command logged at row ``i`` over interval ``i + d`` (zero before the first arrives), so a log's
``tau`` may be the command as computed or as applied.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Segments(NamedTuple):
    """Arrays with a leading segment axis ``S`` and ``K`` intervals each (padded with zero-length
    intervals, whose rows carry no weight).

    commands: ``(S, K, *command_shape)``, the command held over each interval; durations:
    ``(S, K)`` s; measured: ``(S, K + 1, C)``, the channels at each row (0 where absent);
    weight: ``(S, K + 1, C)``, 1 where a row's channel is counted; log: ``(S,)`` which log;
    first_row: ``(S,)`` the row each starts at; continued: ``(S,)`` whether segment ``s + 1``
    continues the same log (its initial state is then tied to this one's end).
    """

    commands: np.ndarray
    durations: np.ndarray
    measured: np.ndarray
    weight: np.ndarray
    log: np.ndarray
    first_row: np.ndarray
    continued: np.ndarray

    @property
    def count(self) -> int:
        return int(self.durations.shape[0])


def applied_commands(commands: np.ndarray, delay: int) -> np.ndarray:
    """The command held over each interval when the log's arrive ``delay`` rows late."""
    if delay == 0:
        return commands
    shifted = np.zeros_like(commands)
    shifted[delay:] = commands[:-delay] if delay < commands.shape[0] else 0.0
    return shifted


def cut(logs, channels: tuple, command: str, rows: int, delay: int = 0) -> Segments:
    """The segments of ``logs`` (:class:`hoopjax.logs.Log`) of ``rows`` intervals each (the last
    of each log may be shorter, down to half of ``rows``; a shorter remainder joins the segment
    before it), measuring ``channels`` and commanded by column ``command``."""
    if rows < 1:
        raise ValueError(f"a segment needs at least one interval, got {rows}")
    pieces = []
    for index, log in enumerate(logs):
        n = len(log)
        if n < 2:
            raise ValueError(f"log {log.source!r} has {n} row; a fit needs at least two")
        starts = list(range(0, n - 1, rows))
        if len(starts) > 1 and (n - 1) - starts[-1] < max(1, rows // 2):
            starts.pop()  # a short remainder joins the last segment
        ends = [*starts[1:], n - 1]
        u = applied_commands(np.asarray(log.columns[command], float), delay)
        y = np.stack(
            [np.asarray(log.columns[c], float) if c in log.columns else np.zeros(n) for c in channels], -1
        )
        present = np.array([c in log.columns for c in channels], float)
        for j, (a, b) in enumerate(zip(starts, ends, strict=True)):
            last = j == len(starts) - 1
            pieces.append((index, a, b, last, u, y, present, np.diff(log.t)))
    K = max(b - a for _, a, b, *_ in pieces)
    C = len(channels)
    S = len(pieces)
    command_shape = np.shape(pieces[0][4])[1:]
    commands = np.zeros((S, K, *command_shape))
    durations = np.zeros((S, K))
    measured = np.zeros((S, K + 1, C))
    weight = np.zeros((S, K + 1, C))
    log_index = np.zeros(S, int)
    first_row = np.zeros(S, int)
    continued = np.zeros(S, bool)
    for s, (index, a, b, last, u, y, present, dts) in enumerate(pieces):
        k = b - a
        commands[s, :k] = u[a:b]
        durations[s, :k] = dts[a:b]
        measured[s, : k + 1] = y[a : b + 1]
        counted = k + 1 if last else k  # the boundary row belongs to the next segment
        weight[s, :counted] = present
        log_index[s], first_row[s], continued[s] = index, a, not last
    return Segments(commands, durations, measured, weight, log_index, first_row, continued)
