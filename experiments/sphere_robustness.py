"""The sphere's robustness over its box: where the geometric PID and the LQI succeed and fail,
and what torque and control rate they need (docs/sphere.md).

Sweeps of the default box (``hoopjax.plants.sphere.distributions.box``: m_s, I_s, m_a and the
pendulum's second moments S_1, S_2, S_3 x U[1 - s, 1 + s], the slope ~ U[0, 10] deg rising along
psi ~ U[0, 360) deg, from rest 3 m from the target), float32, 60 s at dt = 2.5 ms, N rollouts
each, the paper's gains; success is the sweep's (within 1 cm over the final 5 s, never past
100 rad/s or 10 m):

- the spread s of 0.1, 0.3 and 0.5, for the PID and the LQI;
- at s = 0.1: the PID and the LQI sampled at 200, 100, 50 and 25 Hz (zero-order hold, no delay),
  and with a torque limit of 40, 20 and 10 N m on each motor.

and where the PID fails (``--breakdown``, into the same file): the nominal sphere (s = 0) and s = 0.1,
success by the slope (0-2, 2-5, 5-10 deg), by the model error of the pendulum's mass (lighter or
heavier than the model) and by the direction the start lies in (uphill or downhill of the target).

Writes ``docs/results/sphere_robustness.json`` and ``docs/figures/sphere_robustness.png``.
About 4 minutes on two CPU cores (``--n`` sets N, default 256), the breakdown 1 more.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import numpy as np

from hoopjax.actuators import TorqueSource
from hoopjax.core import Hardware, sampled
from hoopjax.plants.sphere import controllers, distributions
from hoopjax.plants.sphere.defaults import SWEEP_DT, SWEEP_T
from hoopjax.sweeps import sweep

ROOT = pathlib.Path(__file__).resolve().parent.parent
RESULTS = ROOT / "docs" / "results" / "sphere_robustness.json"
FIGURE = ROOT / "docs" / "figures" / "sphere_robustness.png"
SPREADS = (0.1, 0.3, 0.5)
RATES = (200.0, 100.0, 50.0, 25.0)
LIMITS = (40.0, 20.0, 10.0)
KEYS = ("success_rate", "diverged_rate", "lost_track_rate", "median_ise", "max_abs_tau_p95")


def run(box, law: str, n: int, hardware: Hardware | None = None) -> dict:
    controller = controllers.controller(law, box.nominal)
    t0 = time.perf_counter()
    result = sweep(box, n=n, controller=controller, T=SWEEP_T, dt=SWEEP_DT, hardware=hardware, progress=False)
    row = {key: result.summary[key] for key in KEYS}
    failed = result.metrics["status"] != 0
    tilt = np.degrees(np.arccos(1.0 - 2.0 * result.metrics["max_excursion"][~failed]))
    row["tilt_p95_deg"] = float(np.percentile(tilt, 95)) if tilt.size else None
    # Where the failures lie: the slope's direction relative to the start (the target is along +e1).
    psi = np.degrees(result.samples["psi"])
    row["failed_downhill_share"] = (
        float(np.mean(np.cos(np.radians(psi[failed])) < 0)) if failed.any() else None
    )
    row["wall_s"] = round(time.perf_counter() - t0, 1)
    return row


def rate(success, mask) -> dict:
    return {"n": int(mask.sum()), "success_rate": float(success[mask].mean()) if mask.any() else None}


def breakdown(n: int) -> dict:
    """Where the PID fails: success rates by slope, by the pendulum mass's model error and by where
    the start lies (the target is 3 m along +e1: the start is downhill of it when cos psi > 0)."""
    out = {}
    for s in (0.0, 0.1):
        box = distributions.box(s)
        result = sweep(box, n=n, controller=controllers.controller("pid", box.nominal), T=SWEEP_T,
                       dt=SWEEP_DT, progress=False)  # fmt: skip
        success = np.asarray(result.metrics["success"], bool)
        beta = np.degrees(result.samples["beta"])
        heavier = result.samples["m_a"] > float(box.nominal.m_a)
        below = np.cos(result.samples["psi"]) > 0  # rising along +e1: the start is below the target
        out[str(s)] = {
            "all": rate(success, np.ones_like(success)),
            "slope_0_2_deg": rate(success, beta < 2),
            "slope_2_5_deg": rate(success, (beta >= 2) & (beta < 5)),
            "slope_5_10_deg": rate(success, beta >= 5),
            "pendulum_heavier_than_model": rate(success, heavier),
            "pendulum_lighter_than_model": rate(success, ~heavier),
            "start_below_target": rate(success, below),
            "start_above_target": rate(success, ~below),
        }
        print("breakdown", s, out[str(s)], flush=True)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=256)
    parser.add_argument("--breakdown", action="store_true", help="only the breakdown, added to the results")
    parser.add_argument("--figure", action="store_true", help="only redraw the figure from the results")
    args = parser.parse_args()
    n = args.n
    if args.figure:
        figure(json.loads(RESULTS.read_text()))
        return
    if args.breakdown:
        record = json.loads(RESULTS.read_text())
        record["breakdown"] = breakdown(2 * n)
        RESULTS.write_text(json.dumps(record, indent=1) + "\n")
        print(f"wrote {RESULTS}")
        return
    record = {"n": n, "T": SWEEP_T, "dt": SWEEP_DT, "spread": {}, "control_rate": {}, "torque_limit": {}}
    for s in SPREADS:
        box = distributions.box(s)
        record["spread"][str(s)] = {law: run(box, law, n) for law in ("pid", "lqi")}
        print("spread", s, record["spread"][str(s)], flush=True)
    box = distributions.box(0.1)
    for rate in RATES:
        hardware = Hardware(timing=sampled(rate, SWEEP_DT))
        record["control_rate"][f"{rate:g}"] = {law: run(box, law, n, hardware) for law in ("pid", "lqi")}
        print("rate", rate, record["control_rate"][f"{rate:g}"], flush=True)
    for limit in LIMITS:
        hardware = Hardware(actuator=TorqueSource(tau_max=limit))
        record["torque_limit"][f"{limit:g}"] = {law: run(box, law, n, hardware) for law in ("pid", "lqi")}
        print("limit", limit, record["torque_limit"][f"{limit:g}"], flush=True)
    RESULTS.write_text(json.dumps(record, indent=1) + "\n")
    figure(record)
    print(f"wrote {RESULTS} and {FIGURE}")


def figure(record: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), layout="constrained")
    panels = (
        ("spread", "box spread s (masses, inertia, moments x U[1-s, 1+s])", float),
        ("control_rate", "control rate (Hz), s = 0.1", float),
        ("torque_limit", "torque limit per motor (N m), s = 0.1", float),
    )
    for ax, (key, label, kind) in zip(axes, panels, strict=True):
        xs = [kind(x) for x in record[key]]
        for law, style in (("pid", "o-"), ("lqi", "s--")):
            ys = [record[key][x][law]["success_rate"] for x in record[key]]
            ax.plot(xs, ys, style, label=law.upper())
        ax.set(xlabel=label, ylabel="success rate", ylim=(-0.03, 1.03))
        if key != "spread":  # the continuous, unlimited loop at s = 0.1, for comparison
            ax.set_xscale("log")
            ax.set_xticks(xs, [f"{x:g}" for x in xs])
            ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            for law, color in (("pid", "C0"), ("lqi", "C1")):
                level = record["spread"]["0.1"][law]["success_rate"]
                ax.axhline(level, color=color, ls=":", lw=1, label=f"{law.upper()}, continuous and unlimited")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.suptitle(f"sphere over its box, {record['n']} rollouts each: 3 m to the target, slope U[0, 10] deg "
                 f"in any direction, {record['T']:g} s")  # fmt: skip
    fig.savefig(FIGURE, dpi=90)


if __name__ == "__main__":
    main()
