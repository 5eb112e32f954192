"""The exported C against hoopjax, for both controllers and both precisions: `hoopjax export`.

For the example robot (hoopjax/robots/gearmotor_hoop.toml: 200 Hz, one period of delay, DC
motor, encoders, IMU noise, estimated velocities, friction) runs `hoopjax export` for the PID
and the LQI in float64 and float32, compiles each example_main.c with the strict flags and
-O2, and records the command's own check (test vectors, closed loop around the C) and the
replay's time per update: docs/results/export_check.json.

    python experiments/export_check.py
"""

from __future__ import annotations

import contextlib
import io
import json
import pathlib
import platform
import re
import subprocess
import tempfile

from hoopjax.cli import main as hoopjax
from hoopjax.export import compile_c, find_compiler

ROOT = pathlib.Path(__file__).resolve().parent.parent
ROBOT = ROOT / "hoopjax" / "robots" / "gearmotor_hoop.toml"


def cpu_name() -> str:
    with contextlib.suppress(OSError):
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown CPU"


def main() -> int:
    compiler = find_compiler()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for controller in ("pid", "lqi"):
            for precision in ("float64", "float32"):
                out = pathlib.Path(tmp) / f"{controller}_{precision}"
                with contextlib.redirect_stdout(io.StringIO()):
                    code = hoopjax(
                        [
                            "export",
                            "--robot",
                            str(ROBOT),
                            "--controller",
                            controller,
                            "--precision",
                            precision,
                            "--out",
                            str(out),
                        ]
                    )
                if code != 0:
                    raise SystemExit(f"export {controller} {precision}: exit {code}")
                check = json.loads((out / "export.json").read_text())["check"]
                binary = out / "replay"
                compile_c([out / "example_main.c", out / "hoop_controller.c"], binary, compiler)
                replay = subprocess.run(
                    [str(binary), str(out / "test_vectors.csv")], capture_output=True, text=True, check=True
                ).stdout
                ns = float(re.search(r"([0-9.]+) ns per update", replay).group(1))
                empty = float(re.search(r"([0-9.]+) ns a call to an empty function", replay).group(1))
                lines = (out / "hoop_controller.c").read_text().count("\n")
                rows.append(
                    {
                        "controller": controller,
                        "precision": precision,
                        **check,
                        "ns_per_update": ns,
                        "ns_per_empty_call": empty,
                        "source_lines": lines,
                    }
                )
                print(
                    f"{controller} {precision}: vectors {check['test_vectors_relative_difference']:.2g}, "
                    f"loop {check['in_loop_max_position_difference_m']:.2g} m, {ns:.1f} ns/update"
                )
    result = {
        "command": "python experiments/export_check.py",
        "robot": "hoopjax/robots/gearmotor_hoop.toml",
        "machine": f"{platform.machine()}, {cpu_name()}",
        "rows": rows,
        "units": {
            "test_vectors_relative_difference": "largest |C - hoopjax| command over the largest |command|",
            "in_loop_max_position_difference_m": "m, over the 30 s run",
            "ns_per_update": "ns per update on this host (-O2), less ns_per_empty_call",
            "ns_per_empty_call": "ns per call of an empty function through the same loop",
        },
    }
    target = ROOT / "docs" / "results" / "export_check.json"
    target.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
