"""Throughput of the standard benchmark with one hardware feature at a time (4096 x 2000 steps).

Writes docs/results/bench_features.json: rollout-steps/s of each configuration and its ratio to
the ideal loop measured in the same run.
"""

from __future__ import annotations

import json
import os
import pathlib

os.environ.setdefault("XLA_FLAGS", f"--xla_force_host_platform_device_count={os.cpu_count() or 1}")

from hoopjax import robot
from hoopjax.bench import BENCH_DT, REALISTIC, run_benchmark
from hoopjax.robot import RobotSettings

ROOT = pathlib.Path(__file__).resolve().parent.parent
NOISE = {"o": 5e-4, "omega": 0.01, "theta_a": 1e-3, "omega_a": 0.02}
CASES = {
    "ideal": RobotSettings(),
    "torque limit 10 N m": RobotSettings(torque_limit=10.0),
    "50 Hz": RobotSettings(control_rate=50.0),
    "50 Hz + 1 period delay": RobotSettings(control_rate=50.0, delay=1),
    "50 Hz + noise": RobotSettings(control_rate=50.0, noise=NOISE),
    "50 Hz + 4096-count encoders": RobotSettings(control_rate=50.0, encoder_counts=4096.0),
    "realistic (all of the above)": REALISTIC,
}


def main() -> None:
    rows, base = {}, None
    for name, settings in CASES.items():
        r = run_benchmark(n=4096, steps=2000, repeats=3, hardware=robot.resolve(settings, BENCH_DT))
        base = base or r["rollout_steps_per_s"]
        rows[name] = {
            "rollout_steps_per_s": r["rollout_steps_per_s"],
            "over_ideal": r["rollout_steps_per_s"] / base,
        }
        print(f"{name:32s} {r['rollout_steps_per_s']:.3g} {rows[name]['over_ideal']:.2f}", flush=True)
    (ROOT / "docs" / "results" / "bench_features.json").write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
