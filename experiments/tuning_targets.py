"""Held-out targets of tuning for a user's problem (docs/tuning.md, "Tuning for your robot").

Each case runs `hoopjax tune` (2048 held-out rollouts, the paper's gains scored on the same
rollouts) and records the tuned-minus-paper paired differences; then `hoopjax falsify` of the
paper's gains on the +-20 % box, with random sampling at the same budget.

    python experiments/tuning_targets.py --out docs/results/tuning_targets.json
    python experiments/tuning_targets.py --gradient windowed --no-falsify \
        --out docs/results/tuning_targets_windowed.json
"""

from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import sys
import tempfile
import time

CASES = {
    "box_20pct_fixed_point": ["--spread", "0.2"],
    "box_20pct_sinusoid": ["--spread", "0.2", "--scenario", "sinusoidal"],
    "example_robot_box_50pct": ["--robot", "hoopjax/robots/gearmotor_hoop.toml"],
    "example_robot_box_50pct_from_paper_gains": [
        "--robot",
        "hoopjax/robots/gearmotor_hoop.toml",
        "--init",
        "16,7,4",
    ],
}


def run(argv: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "hoopjax", *argv], check=True)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/results/tuning_targets.json")
    parser.add_argument("--cases", default=",".join(CASES), help="comma-separated case names")
    parser.add_argument("--gradient", default=None, help="the estimator of every case (default: tune's)")
    parser.add_argument(
        "--no-falsify", action="store_true", help="skip the falsification of the paper's gains"
    )
    args = parser.parse_args()
    extra = [] if args.gradient is None else ["--gradient", args.gradient]
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.cases.split(","):
            out = pathlib.Path(tmp) / name
            wall = run(["tune", *CASES[name], *extra, "--no-progress", "--out", str(out)])
            report = json.loads((out / "gains.json").read_text())
            keep = ("kp", "kd", "ki", "satisfied", "stop_reason", "val_success_rate", "val_success_rate_se",
                    "val_diverged_rate", "val_mean_capped_ise", "val_mean_capped_ise_se", "val_rms_error",
                    "val_max_abs_tau_p95")  # fmt: skip
            results[name] = {
                "flags": CASES[name] + extra,
                "wall_time_s": wall,
                "tuned": {k: report[k] for k in keep},
                "paper": report["paper_gains"],
                "tuned_minus_paper": report["tuned_minus_paper"],
            }
            print(name, json.dumps(results[name]["tuned_minus_paper"]), flush=True)
        if args.no_falsify:
            pathlib.Path(args.out).write_text(json.dumps(results, indent=2) + "\n")
            print(f"wrote {args.out}")
            return
        out = pathlib.Path(tmp) / "falsify"
        # The search of the cost, as recorded (falsify's default target is now the failure margin).
        wall = run(["falsify", "--spread", "0.2", "--target", "cost", "--method", "gradient", "--no-progress",
                    "--out", str(out)])  # fmt: skip
        report = json.loads((out / "falsify.json").read_text())
        results["falsify_paper_gains_box_20pct"] = {"wall_time_s": wall, **report}
        figure = pathlib.Path("docs/figures/falsify_paper_gains_20pct.png")
        figure.write_bytes((out / "worst.png").read_bytes())
    pathlib.Path(args.out).write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
