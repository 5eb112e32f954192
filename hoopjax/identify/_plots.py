"""Figures of an identification: each channel measured against predicted with its residuals,
and the parameters' 95 % intervals."""

from __future__ import annotations

import numpy as np


def _segment_times(identification, logs):
    seg = identification.problem.segments
    times = np.zeros(seg.weight.shape[:2])
    for s in range(seg.count):
        t = logs[int(seg.log[s])].t
        a = int(seg.first_row[s])
        k = int(np.count_nonzero(seg.durations[s])) + 1
        times[s, :k] = t[a : a + k] - t[0]
        times[s, k:] = np.nan
    return times


def fit_figure(identification, logs, units: dict, title: str):
    """Per channel (rows): measured (dots) and the fit's prediction (one line per segment), and
    the residuals with the channel's noise band (1 sigma)."""
    import matplotlib.pyplot as plt

    channels = identification.channels
    seg = identification.problem.segments
    predicted = identification.predicted()
    times = _segment_times(identification, logs)
    fig, axes = plt.subplots(
        len(channels),
        2,
        figsize=(12, 2.4 * len(channels) + 0.8),
        squeeze=False,
        sharex=True,
        gridspec_kw={"width_ratios": [3, 2]},
    )
    first = int(seg.log[0])
    for j, c in enumerate(channels):
        ax, ax_r = axes[j]
        for s in range(seg.count):
            if int(seg.log[s]) != first:
                continue  # the first log only: several logs would overlap in time
            counted = seg.weight[s, :, j] > 0
            t = times[s]
            ax.plot(
                t[counted],
                seg.measured[s, counted, j],
                ".",
                color="0.6",
                ms=2,
                label="measured" if s == 0 else None,
            )
            ok = np.isfinite(t)
            ax.plot(t[ok], predicted[s, ok, j], color="tab:blue", lw=1, label="predicted" if s == 0 else None)
            ax_r.plot(
                t[counted], seg.measured[s, counted, j] - predicted[s, counted, j], ".", color="tab:red", ms=2
            )
        sigma = identification.noise[c]
        ax_r.axhspan(-sigma, sigma, color="tab:green", alpha=0.2, label=f"noise sigma {sigma:.3g}")
        ax.set_ylabel(f"{c} ({units.get(c, '')})")
        ax_r.set_ylabel(f"residual ({units.get(c, '')})")
        ax_r.legend(loc="upper right", fontsize=8)
        if j == 0:
            ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("t (s)")
    axes[-1, 1].set_xlabel("t (s)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def intervals_figure(identification, title: str):
    """One panel per parameter, in its unit: the estimate, its 95 % interval and the start (the
    robot file's value, dashed); a parameter the logs cannot determine is marked so."""
    import matplotlib.pyplot as plt

    estimates = identification.estimates
    fig, axes = plt.subplots(len(estimates), 1, figsize=(7, 1.0 * len(estimates) + 1.0), squeeze=False)
    for ax, e in zip(axes[:, 0], estimates, strict=True):
        ax.set_yticks([])
        ax.set_ylabel(e.name, rotation=0, ha="right", va="center")
        ax.axvline(e.start, color="0.4", ls="--", lw=1, label="start")
        if not e.identifiable:
            ax.text(
                0.5,
                0.5,
                "not identifiable" + (" (held at the start)" if e.held else ""),
                transform=ax.transAxes,
                ha="center",
                va="center",
                color="tab:red",
            )
            continue
        lo, hi = e.ci95
        ax.errorbar(
            [e.value],
            [0],
            xerr=[[e.value - lo], [hi - e.value]],
            fmt="o",
            color="tab:blue",
            capsize=5,
            label="estimate, 95 %",
        )
        ax.set_xlabel(f"{e.unit}: {e.value:.5g}, 95 % [{lo:.5g}, {hi:.5g}]", fontsize=8)
        ax.ticklabel_format(axis="x", useOffset=False)  # the values themselves, not an offset
    handles, labels = axes[0, 0].get_legend_handles_labels()
    for ax in axes[1:, 0]:  # one entry per kind, whichever panel has it
        for h, label in zip(*ax.get_legend_handles_labels(), strict=True):
            if label not in labels:
                handles.append(h)
                labels.append(label)
    fig.suptitle(title, fontsize=10)
    fig.legend(handles, labels, loc="upper right", fontsize=7, ncol=2)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    return fig
