"""Rare failures of the paper's gains on a narrow box: found by falsification, and their
probability estimated by cross-entropy importance sampling and checked against brute force.

The box: masses and inertias within +-10 % of the paper's nominal hoop, |beta| <= 5 deg, the
paper's gains (16, 7, 4), the fixed point, 40 s at dt = 2.5 ms (``hoopjax sweep --spread 0.1
--beta-deg 5``).

1. Brute force: BRUTE rollouts of the box (``hoopjax sweep``), the failures counted, with the
   exact (Clopper-Pearson) 95 % interval.
2. Cross-entropy importance sampling (``hoopjax falsify --probability``'s estimator) from
   SEEDS seeds: each estimate, its interval, its relative standard error and its rollouts.
3. ``hoopjax falsify`` with its defaults from SEEDS seeds: whether it found a diverging plant,
   and that plant rerun by ``hoopjax simulate --x64`` at half the step; the same search on the
   cost (``--target cost``), and random sampling at the same budget, for comparison.
4. A box where nothing fails (+-5 %, |beta| <= 2 deg): ``falsify --probability`` reports no
   failure, a Monte-Carlo bound and no cross-entropy estimate.

    python experiments/rare_failures.py [BRUTE] [SEEDS]   # defaults 2097152 and 3: ~25 min on 2 cores
"""

from __future__ import annotations

import json
import pathlib
import shlex
import subprocess
import sys
import tempfile
import time

import numpy as np

from hoopjax.sweeps import box, clopper_pearson, failure_probability, sweep

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "results" / "rare_failures.json"
FIGURE = ROOT / "docs" / "figures" / "rare_failures.png"
NARROW = ["--spread", "0.1", "--beta-deg", "5"]
HORIZON = {"T": 40.0, "dt": 0.0025}


def hoopjax(*args: str) -> str:
    done = subprocess.run(
        [sys.executable, "-m", "hoopjax", *args], check=True, capture_output=True, text=True
    )
    return done.stdout


def brute_force(n: int) -> dict:
    start = time.perf_counter()
    failed = np.zeros(0, bool)
    # In sweeps of 2^20 (each a fresh seed), so the results of one fit in memory.
    for seed in range(-(-n // 2**20)):
        size = min(2**20, n - seed * 2**20)
        result = sweep(box(0.1, 5.0), n=size, seed=seed, progress=True, **HORIZON)
        failed = np.concatenate([failed, result.metrics["status"] != 0])
    k = int(failed.sum())
    lo, hi = clopper_pearson(k, n)
    return {"rollouts": n, "failures": k, "estimate": k / n, "ci95": [lo, hi],
            "wall_time_s": time.perf_counter() - start}  # fmt: skip


def cross_entropy_runs(seeds: int) -> list:
    runs = []
    for seed in range(seeds):
        start = time.perf_counter()
        result = failure_probability(box(0.1, 5.0), monte_carlo_rollouts=None, seed=seed, **HORIZON)
        estimate = result["estimates"][0].as_dict()
        estimate["wall_time_s"] = time.perf_counter() - start
        estimate["design_point_z"] = [float(v) for v in result["design_point"]]
        runs.append(estimate)
        print(f"cross entropy, seed {seed}: {estimate['estimate']:.4g} {estimate['ci95']}", flush=True)
    return runs


def falsify_runs(seeds: int, work: pathlib.Path) -> list:
    runs = []
    for seed in range(seeds):
        out = work / f"falsify_{seed}"
        start = time.perf_counter()
        hoopjax("falsify", *NARROW, "--seed", str(seed), "--no-progress", "--out", str(out))
        wall = time.perf_counter() - start
        report = json.loads((out / "falsify.json").read_text())
        methods = {k: {f: v for f, v in m.items() if f != "progress"} for k, m in report["methods"].items()}
        run = {
            "seed": seed,
            "wall_time_s": wall,
            "failure_found": report["failure_found"],
            "methods": methods,
        }
        if report["failures"]:
            failing = report["failures"][0]
            rerun = work / f"rerun_{seed}.npz"
            hoopjax(*shlex.split(failing["simulate"])[1:], "--x64", "--dt", "0.00125", "--out", str(rerun))
            with np.load(rerun) as r:
                run["failing_plant"] = {"plant": failing["plant"], "beta_deg": failing["beta_deg"],
                                        "method": failing["method"], "margin": failing["margin"],
                                        "simulate": failing["simulate"]}  # fmt: skip
                run["rerun_x64_half_step"] = {"status": int(r["metric_status"]),
                                              "failure_time_s": float(r["metric_failure_time"])}  # fmt: skip
        if seed == 0:
            for name in ("worst.png",):
                (ROOT / "docs" / "figures" / "falsify_narrow_box.png").write_bytes((out / name).read_bytes())
        runs.append(run)
        print(f"falsify, seed {seed}: failure found {run['failure_found']}", flush=True)
    out = work / "falsify_cost"
    hoopjax(
        "falsify", *NARROW, "--target", "cost", "--method", "gradient", "--no-progress", "--out", str(out)
    )
    report = json.loads((out / "falsify.json").read_text())
    worst = report["worst"]
    runs.append({"seed": 0, "target": "cost", "failure_found": report["failure_found"],
                 "worst_margin": worst["margin"], "worst_status": worst["status"]})  # fmt: skip
    return runs


def no_failure_case(work: pathlib.Path) -> dict:
    out = work / "safe"
    printed = hoopjax("falsify", "--spread", "0.05", "--beta-deg", "2", "--probability", "--no-progress",
                      "--out", str(out))  # fmt: skip
    report = json.loads((out / "falsify.json").read_text())
    return {"box": "+-5 %, |beta| <= 2 deg", "failure_found": report["failure_found"],
            "failures_reported": len(report["failures"]),
            "failure_probability": report["failure_probability"],
            "printed": printed.strip().splitlines()}  # fmt: skip


def figure(result: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4))
    brute = result["brute_force"]
    ax.axhspan(*brute["ci95"], color="tab:blue", alpha=0.2,
               label=f"brute force, {brute['rollouts']:,} rollouts: 95 % interval")  # fmt: skip
    ax.axhline(brute["estimate"], color="tab:blue", lw=1)
    for i, run in enumerate(result["cross_entropy"]):
        lo, hi = run["ci95"]
        ax.errorbar([i], [run["estimate"]], yerr=[[run["estimate"] - lo], [hi - run["estimate"]]], fmt="o",
                    color="tab:orange", capsize=5,
                    label="cross entropy, 95 % interval" if i == 0 else None)  # fmt: skip
        ax.annotate(f"{run['rollouts']:,} rollouts", (i, hi), textcoords="offset points", xytext=(0, 6),
                    ha="center", fontsize=8)  # fmt: skip
    ax.set_xticks(range(len(result["cross_entropy"])))
    ax.set_xticklabels([f"seed {i}" for i in range(len(result["cross_entropy"]))])
    ax.set_xlim(-0.7, len(result["cross_entropy"]) - 0.3)
    ax.set_ylabel("P(fail)")
    ax.set_title("paper's gains, masses and inertias ±10 %, |beta| ≤ 5 deg, 40 s", fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(FIGURE, dpi=120)


def main() -> int:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 2**21
    seeds = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    work = pathlib.Path(tempfile.mkdtemp(prefix="hoopjax-rare-"))
    result = {"box": "m_h, I_h, m_a, I_a x U[0.9, 1.1], beta ~ U[-5, 5] deg", "gains": [16, 7, 4], **HORIZON}
    result["falsify"] = falsify_runs(seeds, work)
    result["no_failure_case"] = no_failure_case(work)
    result["cross_entropy"] = cross_entropy_runs(seeds)
    result["brute_force"] = brute_force(n)
    lo, hi = result["brute_force"]["ci95"]
    result["cross_entropy_within_brute_force_interval"] = [
        lo <= r["estimate"] <= hi for r in result["cross_entropy"]
    ]
    result["cross_entropy_rollouts_over_brute_force"] = (
        max(r["rollouts"] for r in result["cross_entropy"]) / n
    )
    OUT.write_text(json.dumps(result, indent=2) + "\n")
    figure(result)
    print(
        json.dumps(
            {k: result[k] for k in ("brute_force", "cross_entropy_within_brute_force_interval")}, indent=2
        )
    )
    print(f"wrote {OUT} and {FIGURE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
