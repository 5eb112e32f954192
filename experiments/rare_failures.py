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

5. The evidence behind the margin's excursion term and the estimator's design: which rollouts the
   margin ranks nearest to failure with and without it; how high the pendulum swings; the
   estimator on failure sets of known probability; one Gaussian against the mixture on a failure
   set in two pieces.

    python experiments/rare_failures.py                    # every part: ~30 min on 2 cores
    python experiments/rare_failures.py --parts swing,known_answers   # some (the others keep their record)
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
from hoopjax.utils import finite_or_none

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
    failed, where = np.zeros(0, bool), []
    # In sweeps of 2^20 (each a fresh seed), so the results of one fit in memory.
    for seed in range(-(-n // 2**20)):
        size = min(2**20, n - seed * 2**20)
        result = sweep(box(0.1, 5.0), n=size, seed=seed, progress=True, **HORIZON)
        now = result.metrics["status"] != 0
        failed = np.concatenate([failed, now])
        for i in np.flatnonzero(now):  # each failure's plant, incline and failure time
            sample = {k: float(result.samples[k][i]) for k in ("m_h", "I_h", "m_a", "I_a", "beta")}
            where.append({"seed": seed, "index": int(i),
                          "failure_time_s": float(result.metrics["failure_time"][i]), **sample})  # fmt: skip
    k = int(failed.sum())
    lo, hi = clopper_pearson(k, n)
    return {"rollouts": n, "failures": k, "estimate": k / n, "ci95": [lo, hi],
            "wall_time_s": time.perf_counter() - start, "failed_rollouts": where}  # fmt: skip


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


def margin_ranking() -> dict:
    """Which rollouts the margin calls nearest to failure, with and without the excursion term:
    the share of the 130 it ranks first (0.1 % of 131,072) that lie in a neighbourhood of the
    failures (m_h, m_a, I_a in the upper 40 / 20 / 20 % of their ranges, beta within 1 deg of -5)."""
    result = sweep(box(0.1, 5.0), n=131_072, seed=0, progress=False, **HORIZON)
    m, samples = result.metrics, result.samples
    nominal = box(0.1, 5.0).nominal
    z = {k: (samples[k] / getattr(nominal, k) - 0.9) / 0.2 for k in ("m_h", "m_a", "I_a")}
    z_beta = (samples["beta"] + np.radians(5.0)) / np.radians(10.0)
    near = (z["m_h"] > 0.6) & (z["m_a"] > 0.8) & (z["I_a"] > 0.8) & (z_beta < 0.1)
    failed = m["status"] != 0
    without = np.maximum(m["max_abs_omega_a"] / 100 - 1, -1 / (1 + m["tail_max_abs_error"] / 0.01))
    ranked = {"with_excursion": m["margin"], "without_excursion": np.where(failed, m["margin"], without)}
    share = {name: float(near[np.argsort(-v, kind="stable")[:130]].mean()) for name, v in ranked.items()}
    return {
        "rollouts": 131_072,
        "neighbourhood_share_of_box": float(near.mean()),
        "share_of_first_130": share,
    }


def swing() -> dict:
    """How high the pendulum swings under the paper's gains (max |theta_a + beta| over 40 s, rad),
    at the box's centre and near its failing corner; and the corner plant one step of beta away
    from the failures, which goes around later than 40 s."""
    from hoopjax.plants.hoop.scenarios import paper_scenario

    nominal = box(0.1, 5.0).nominal

    def plant(z):
        return {
            k: getattr(nominal, k) * (0.9 + 0.2 * v)
            for k, v in zip(("m_h", "I_h", "m_a", "I_a"), z, strict=True)
        }

    corner = (0.928, 0.635, 0.894, 0.963)  # a failing plant of the brute force (m_h, I_h, m_a, I_a)
    out = {}
    for name, z, beta_deg, T in (("centre", (0.5,) * 4, 0.0, 40.0), ("corner, beta 0", corner, 0.0, 40.0),
                                 ("corner, beta -4.7 deg, 80 s", corner, -4.7, 80.0)):  # fmt: skip
        run = paper_scenario("fixed_point", beta_deg=beta_deg, plant_overrides=plant(z), plant_scale=1.0,
                             T=T, dt=0.0025).run()  # fmt: skip
        angle = np.abs(np.asarray(run.states.theta_a) + np.radians(beta_deg))
        alive = np.asarray(run.t) <= float(run.metrics.failure_time)
        metrics = run.metrics
        out[name] = {"max_abs_angle_from_hanging_rad": float(angle[alive].max()),
                     "status": int(metrics.status),
                     "failure_time_s": float(metrics.failure_time)}  # fmt: skip
    return out


KNOWN = {
    "half-space 1e-4": (lambda z: z[:, 0] - (1 - 1e-4), 1e-4),
    "slab corner 1e-4": (
        lambda z: np.minimum(np.minimum(0.02 - z[:, 4], z[:, 3] - 0.9), z[:, 2] - 0.95),
        1e-4,
    ),
    "two slabs 1e-4": (lambda z: np.maximum(z[:, 0] - (1 - 5e-5), 5e-5 - z[:, 0]), 1e-4),
    "two corners 2e-4": (
        lambda z: np.maximum(
            np.minimum(z[:, 0] - 0.99, z[:, 1] - 0.99), np.minimum(0.01 - z[:, 0], 0.01 - z[:, 2])
        ),
        2e-4,
    ),
    "large set 0.235": (lambda z: np.maximum(z[:, 0] - 0.85, 0.1 - z[:, 1]), 1 - 0.85 * 0.9),
}


def known_answers(seeds: int = 20) -> dict:
    """The estimator on failure sets of known probability in the 5-D cube, ``seeds`` seeds each."""
    from hoopjax.sweeps import cross_entropy

    out = {}
    for name, (margin_of, p) in KNOWN.items():
        runs = [cross_entropy(margin_of, 5, seed=s).estimate for s in range(seeds)]
        values = np.array([r.estimate for r in runs])
        out[name] = {"answer": p, "mean_over_answer": float(values.mean() / p),
                     "spread_over_answer": float(values.std() / p),
                     "mean_relative_std_error": float(np.mean([r.details["relative_std_error"]
                                                               for r in runs])),
                     "intervals_holding_it": sum(r.ci95 is not None and r.ci95[0] <= p <= r.ci95[1]
                                                 for r in runs),
                     "seeds": seeds}  # fmt: skip
    return out


def mixture_against_single(seeds: int = 3) -> dict:
    """A failure set in two pieces (+-30 %, |beta| <= 10 deg, 10 s at dt = 10 ms: one piece at each
    end of the incline range): one Gaussian against the mixture, beside Monte Carlo."""
    from hoopjax.sweeps._probability import CE_COMPONENTS

    wide, horizon = box(0.3, 10.0), {"T": 10.0, "dt": 0.01}
    plain = sweep(wide, n=2**17, seed=1, progress=False, **horizon)
    k = int((plain.metrics["status"] != 0).sum())
    out = {"monte_carlo": {"rollouts": 2**17, "failures": k, "estimate": k / 2**17,
                           "ci95": list(clopper_pearson(k, 2**17))}}  # fmt: skip
    for components in (1, CE_COMPONENTS):
        runs = []
        for seed in range(seeds):
            result = failure_probability(wide, monte_carlo_rollouts=None, components=components, seed=seed,
                                         **horizon)  # fmt: skip
            e = result["estimates"][0]
            runs.append({"estimate": e.estimate, "ci95": e.ci95, "components": e.details["components"]})
        out[f"at most {components} component(s)"] = runs
    return out


PARTS = ("falsify", "no_failure_case", "cross_entropy", "brute_force", "margin_ranking", "swing",
         "known_answers", "mixture_against_single")  # fmt: skip


def main() -> int:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--brute", type=int, default=2**21, help="brute-force rollouts (default 2^21)")
    parser.add_argument("--seeds", type=int, default=3, help="seeds of falsify and cross entropy (default 3)")
    parser.add_argument(
        "--parts", default=",".join(PARTS), help="the parts to run (the others keep their record)"
    )
    args = parser.parse_args()
    parts = args.parts.split(",")
    work = pathlib.Path(tempfile.mkdtemp(prefix="hoopjax-rare-"))
    result = json.loads(OUT.read_text()) if OUT.exists() else {}
    result.update(box="m_h, I_h, m_a, I_a x U[0.9, 1.1], beta ~ U[-5, 5] deg", gains=[16, 7, 4], **HORIZON)
    runs = {"falsify": lambda: falsify_runs(args.seeds, work),
            "no_failure_case": lambda: no_failure_case(work),
            "cross_entropy": lambda: cross_entropy_runs(args.seeds),
            "brute_force": lambda: brute_force(args.brute),
            "margin_ranking": margin_ranking, "swing": swing, "known_answers": known_answers,
            "mixture_against_single": mixture_against_single}  # fmt: skip
    for part in parts:
        print(f"{part} ...", flush=True)
        result[part] = runs[part]()
    lo, hi = result["brute_force"]["ci95"]
    result["cross_entropy_within_brute_force_interval"] = [
        lo <= r["estimate"] <= hi for r in result["cross_entropy"]
    ]
    result["cross_entropy_rollouts_over_brute_force"] = (
        max(r["rollouts"] for r in result["cross_entropy"]) / result["brute_force"]["rollouts"]
    )
    OUT.write_text(json.dumps(finite_or_none(result), indent=2, allow_nan=False) + "\n")
    figure(result)
    print(json.dumps({k: result[k] for k in parts}, indent=2, default=str)[:4000])
    print(f"wrote {OUT} and {FIGURE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
