"""The shipped example robot (hoopjax/robots/gearmotor_hoop.toml) over the default box.

Runs `hoopjax sweep` with the robot file for the geometric PID and for LQI, and the ideal loop
for reference, on the same 2048 rollouts (seed 0); writes docs/results/robot_example.json.
"""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
ROBOT = ROOT / "hoopjax" / "robots" / "gearmotor_hoop.toml"
KEYS = ("success_rate", "diverged_rate", "lost_track_rate", "mean_capped_ise", "median_ise",
        "max_abs_tau_median", "max_abs_tau_p95", "rollout_steps_per_s", "n", "dt", "seed")  # fmt: skip


def run(*flags: str) -> dict:
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "hoopjax", "sweep", "--n", "2048", "--no-progress", *flags, "--out", out]
        subprocess.run(cmd, check=True, capture_output=True)
        summary = json.loads((pathlib.Path(out) / "summary.json").read_text())
    return {k: summary[k] for k in KEYS} | {"hardware": summary["hardware"]}


def main() -> None:
    results = {
        "pid": run("--robot", str(ROBOT)),
        "lqi": run("--robot", str(ROBOT), "--controller", "lqi"),
        "ideal_pid": run(),
        "ideal_lqi": run("--controller", "lqi"),
    }
    path = ROOT / "docs" / "results" / "robot_example.json"
    path.write_text(json.dumps(results, indent=1) + "\n")
    for name, r in results.items():
        print(name, {k: r[k] for k in KEYS[:7]})


if __name__ == "__main__":
    main()
