"""From a robot's log to gains for it: identify, tune on the identified box, score on the truth.

The robot: the paper's hoop whose builder's file (``builder.toml``: the paper's nominal values)
is wrong about what cannot be weighed: the true robot has I_h = 0.026 kg m^2 (file 0.021),
I_a = 0.030 (0.035) and m_a = 3.6 kg (3.28). Its log: 10 s of the paper's fixed point under the
paper's gains, the builder's model in the controller, at 200 Hz on a 20 deg floor, with noise
(o 1 mm, theta_a 2 mrad, rates 0.02 rad/s).

1. ``hoopjax identify`` of I_h, I_a, m_a and the incline from the log and the builder's file.
2. ``hoopjax tune`` three ways, each for a deployment on inclines of up to 20 deg: on the
   identified box (``--robot identified/robot.toml --box-from identified/identify.json``), on
   the truth (the true robot's file, no spread), and on the builder's file with the default
   +-50 % box.
3. Each result's gains, with the controller's model it was tuned with, scored on the true robot:
   SCORE rollouts, beta ~ U[-20, 20] deg, 40 s, success as the sweep defines it.

    python experiments/identify_end_to_end.py        # about 6 minutes on 2 cores
"""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys
import tempfile

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

from hoopjax import robot  # noqa: E402
from hoopjax.core import Hardware, TorqueSource, sampled  # noqa: E402
from hoopjax.logs import write_log  # noqa: E402
from hoopjax.plants.hoop import Box, Gains, pendulum  # noqa: E402
from hoopjax.plants.hoop.controllers import controller  # noqa: E402
from hoopjax.plants.hoop.scenarios import paper_scenario  # noqa: E402
from hoopjax.sweeps import sweep  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "results" / "identify_end_to_end.json"
TRUE = {"I_h": 0.026, "I_a": 0.030, "m_a": 3.6}
NOISE = {"o": 1e-3, "omega": 0.02, "theta_a": 2e-3, "omega_a": 0.02}
SCORE = 4096


def hoopjax(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "hoopjax", *args], check=True)


def main() -> int:
    work = pathlib.Path(tempfile.mkdtemp(prefix="hoopjax-e2e-"))
    builder = pendulum()
    truth = builder.replace(**TRUE)
    (work / "builder.toml").write_text(robot.to_toml(robot.RobotSettings(plant=builder.as_dict())))
    (work / "true.toml").write_text(robot.to_toml(robot.RobotSettings(plant=truth.as_dict())))
    # The log: the true robot under the builder's controller.
    hardware = Hardware(actuator=TorqueSource(), timing=sampled(200.0, 1e-3))
    scenario = paper_scenario("fixed_point", plant_scale=1.0, plant_overrides=TRUE, hardware=hardware,
                              T=10.0, dt=1e-3)  # fmt: skip
    trajectory = scenario.run(dtype="float64")
    rows = np.arange(0, trajectory.t.shape[0] - 1, 5)
    rng = np.random.default_rng(0)
    columns = {"tau": np.asarray(trajectory.command)[rows]}
    for name, sigma in NOISE.items():
        true = np.asarray(getattr(trajectory.states, name))[rows]
        columns[name] = true + sigma * rng.normal(size=rows.size)
    log = work / "log.csv"
    write_log(log, np.asarray(trajectory.t)[rows], columns, comment="identify_end_to_end.py")

    hoopjax("identify", str(log), "--robot", str(work / "builder.toml"), "--params", "I_h,I_a,m_a,beta_deg",
            "--no-progress", "--no-figure", "--out", str(work / "identified"))  # fmt: skip
    identified = json.loads((work / "identified" / "identify.json").read_text())
    runs = {
        "identified box": ["--robot", str(work / "identified" / "robot.toml"),
                           "--box-from", str(work / "identified" / "identify.json")],
        "truth": ["--robot", str(work / "true.toml"), "--spread", "0"],
        "default +-50 % box": ["--robot", str(work / "builder.toml")],
    }  # fmt: skip
    models = {"identified box": work / "identified" / "robot.toml", "truth": work / "true.toml",
              "default +-50 % box": work / "builder.toml"}  # fmt: skip
    score_box = Box(nominal=truth, factors=(), beta=(-np.radians(20.0), np.radians(20.0)))
    results = {}
    for label, args in runs.items():
        out = work / label.replace(" ", "_").replace("%", "pc").replace("+-", "pm")
        hoopjax("tune", *args, "--no-progress", "--out", str(out))
        gains = json.loads((out / "gains.json").read_text())
        k = Gains(gains["kp"], gains["kd"], gains["ki"])
        model = pendulum().replace(**robot.load_robot(models[label]).plant)
        scored = sweep(score_box, n=SCORE, seed=11, controller=controller("pid", model, k), progress=False)
        results[label] = {"gains": [k.kp, k.kd, k.ki], "controller_model": model.as_dict(),
                          "success_on_truth": scored.summary["success_rate"],
                          "diverged_on_truth": scored.summary["diverged_rate"]}  # fmt: skip
        print(label, results[label], flush=True)
    paper = sweep(score_box, n=SCORE, seed=11, controller=controller("pid", builder, Gains(16.0, 7.0, 4.0)),
                  progress=False)  # fmt: skip
    record = {
        "truth": TRUE,
        "builder": {k: getattr(builder, k) for k in TRUE},
        "identified": {k: identified["parameters"][k] for k in (*TRUE, "beta_deg")},
        "score": {"rollouts": SCORE, "beta_deg": [-20, 20], "T_s": 40, "definition": "the sweep's success"},
        "paper_gains_builder_model": {"success_on_truth": paper.summary["success_rate"]},
        "tuned": results,
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps(record, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
