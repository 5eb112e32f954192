"""How coarse can the sweep's RK4 step be? Outcomes at several dt against dt = 1 ms.

The same 2000 box rollouts (paper gains, 40 s) at each step size: the share of
rollouts whose success and divergence verdicts agree with dt = 1 ms, the
diverged rate, and the 99th percentile of the relative ISE difference over
rollouts that survive at both. Writes docs/results/sweep_dt_accuracy.json.

    python experiments/sweep_dt_accuracy.py [--n 2000]
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys

os.environ.setdefault("XLA_FLAGS", f"--xla_force_host_platform_device_count={os.cpu_count() or 1}")

import numpy as np

from hoopjax.sweeps import sweep

OUT = pathlib.Path(__file__).resolve().parent.parent / "docs" / "results" / "sweep_dt_accuracy.json"
STEPS = (0.01, 0.005, 0.004, 0.0025, 0.002)
REFERENCE = 0.001


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000)
    args = ap.parse_args(argv)
    ref = sweep(n=args.n, seed=0, dt=REFERENCE, progress=False).metrics
    rows = []
    for dt in STEPS:
        m = sweep(n=args.n, seed=0, dt=dt, progress=False).metrics
        both = ~ref["diverged"] & ~m["diverged"]
        rel = np.abs(m["ise"][both] - ref["ise"][both]) / np.maximum(np.abs(ref["ise"][both]), 1e-12)
        rows.append(
            {
                "dt": dt,
                "success_agrees": float(np.mean(m["success"] == ref["success"])),
                "diverged_agrees": float(np.mean(m["diverged"] == ref["diverged"])),
                "diverged_rate": float(np.mean(m["diverged"])),
                "ise_rel_diff_p99": float(np.percentile(rel, 99)) if rel.size else None,
            }
        )
        print(json.dumps(rows[-1]))
    reference_diverged = float(np.mean(ref["diverged"]))
    result = {
        "n": args.n,
        "reference_dt": REFERENCE,
        "reference_diverged_rate": reference_diverged,
        "rows": rows,
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
