"""Identification: interval coverage over noise seeds, and the speed of forward-mode Jacobians
against finite differences (docs/identification.md, docs/performance.md).

1. Coverage: the paper's closed loop at 100 Hz on the nominal robot (20 deg incline), 6 s logged
   with noise (o 1 mm, theta_a 2 mrad, rates 0.02 rad/s); I_h, I_a and beta_deg identified from
   starts 20-40 % off, for SEEDS noise seeds. Counted: how often each 95 % interval holds the truth,
   and the largest error in standard errors.
2. Speed: the example robot (DC motor, friction) on the fixed-point scenario for 30 s, logged at
   its 200 Hz; five parameters (I_h, I_a, beta_deg, viscous, coulomb); the fit timed from a fresh
   process (compilation included), and the same fit with the Jacobian by central differences of the
   same batched prediction (two predictions per unknown of a segment), in one run.

3. Coverage as in 1 with a dither added to the controller's command (``DITHER``: +-1 N m, its
   sign switching every 5 control periods; the log records the command sent, dither included).

    python experiments/identify_study.py [SEEDS] [PARTS]   # PARTS: speed,coverage,coverage_dithered
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import subprocess
import sys
import time

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

from hoopjax import plants, robot  # noqa: E402
from hoopjax.core import CommandReplay, Dithered, Hardware, TorqueSource, sampled  # noqa: E402
from hoopjax.identify import ShootingProblem, identify  # noqa: E402
from hoopjax.identify import _identify as engine  # noqa: E402
from hoopjax.logs import Log, write_log  # noqa: E402
from hoopjax.plants.hoop.scenarios import paper_scenario  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "results" / "identify_study.json"
HOOP = plants.load("hoop")
NOISE = {"o": 1e-3, "omega": 0.02, "theta_a": 2e-3, "omega_a": 0.02}
TRUTH = {"I_h": 0.021, "I_a": 0.035, "beta_deg": 20.0}


#: The dither of the dithered study: +-1 N m, switching sign every 5 control periods (known, and
#: recorded in the log's command column with the controller's own command).
DITHER = 1.0


def closed_loop_log(T, rate, dt, seed, hardware=None, settings_plant=None, dither=0.0):
    hardware = hardware or Hardware(actuator=TorqueSource(), timing=sampled(rate, dt))
    scenario = paper_scenario("fixed_point", plant_scale=1.0, hardware=hardware, T=T, dt=dt,
                              nominal_overrides=settings_plant)  # fmt: skip
    system = scenario.system
    if dither:
        times = np.arange(0.0, T, 1 / rate)
        square = dither * np.where(np.arange(times.size) // 5 % 2 == 0, 1.0, -1.0)
        dithered = Dithered(system.controller, CommandReplay(times, square, 0.5 / rate))
        system = dataclasses.replace(system, controller=dithered)
        scenario = dataclasses.replace(scenario, system=system)
    trajectory = scenario.run(dtype="float64")
    if int(trajectory.metrics.status) != 0:
        raise RuntimeError(f"the logged run failed at t = {float(trajectory.metrics.failure_time):g} s")
    rows = np.arange(0, trajectory.t.shape[0] - 1, round(1 / (rate * dt)))
    rng = np.random.default_rng(seed)
    columns = {"tau": np.asarray(trajectory.command)[rows]}
    for name, sigma in NOISE.items():
        columns[name] = np.asarray(getattr(trajectory.states, name))[rows] + sigma * rng.normal(
            size=rows.size
        )
    return scenario.system, Log(np.asarray(trajectory.t)[rows], columns, f"seed {seed}")


def coverage(seeds: int, dither: float = 0.0) -> dict:
    system, _ = closed_loop_log(6.0, 100.0, 1e-3, 0, dither=dither)
    start = dataclasses.replace(system, plant=dataclasses.replace(
        system.plant, params=system.plant.params.replace(I_h=0.028, I_a=0.028), beta=0.0))  # fmt: skip
    hits = {name: 0 for name in TRUTH}
    worst = {name: 0.0 for name in TRUTH}
    walls = []
    for seed in range(seeds):
        _, log = closed_loop_log(6.0, 100.0, 1e-3, seed, dither=dither)
        result = identify(start, HOOP, [log], list(TRUTH), starts=1)
        walls.append(result.wall_time_s)
        for e in result.estimates:
            lo, hi = e.ci95
            hits[e.name] += int(lo <= TRUTH[e.name] <= hi)
            worst[e.name] = max(worst[e.name], abs(e.value - TRUTH[e.name]) / e.std_error)
        found = ", ".join(f"{e.name} {e.value:.6g} ± {e.std_error:.2g}" for e in result.estimates)
        print(f"seed {seed}: {found}", flush=True)
    return {
        "seeds": seeds,
        "dither_N_m": dither,
        "coverage_95": {name: hits[name] / seeds for name in TRUTH},
        "largest_error_in_std_errors": worst,
        "median_fit_wall_s": float(np.median(walls)),
    }


class DifferenceJacobian(ShootingProblem):
    """The same problem with its tangents from central differences of the batched prediction."""

    def _run(self, z, jacobian: bool):
        if not jacobian:
            return super()._run(z, False)
        n_p, n_x = len(self.parameters), self.state_size
        primal = super()._run(z, False)
        predicted, end = (np.asarray(a) for a in primal)
        S = self.segments.count
        dy = np.zeros((S, n_p + n_x, *predicted.shape[1:]))
        dend = np.zeros((S, n_p + n_x, n_x))
        c, X = self.split(z)
        for j in range(n_p + n_x):  # a parameter moves every segment; a state entry, each its own
            h = 1e-6 * max(1.0, abs(c[j]) if j < n_p else float(np.max(np.abs(X[:, j - n_p]))))
            e = np.zeros_like(z)
            if j < n_p:
                e[j] = h
            else:
                e[n_p + np.arange(S) * n_x + (j - n_p)] = h
            plus = [np.asarray(a) for a in super()._run(z + e, False)]
            minus = [np.asarray(a) for a in super()._run(z - e, False)]
            dy[:, j] = (plus[0] - minus[0]) / (2 * h)
            dend[:, j] = (plus[1] - minus[1]) / (2 * h)
        return (predicted, end), (dy, dend)


def example_robot_log(path: pathlib.Path):
    settings = robot.load_robot(ROOT / "hoopjax" / "robots" / "gearmotor_hoop.toml")
    dt = 1e-3
    hardware = robot.resolve(settings, dt)  # the robot as its file describes it: delay, sensors
    system, log = closed_loop_log(30.0, 200.0, dt, 0, hardware=hardware, settings_plant=settings.plant)
    write_log(
        path, log.t, log.columns, comment="experiments/identify_study.py: example robot, 30 s at 200 Hz"
    )
    return system, log


def speed() -> dict:
    path = pathlib.Path("/tmp/hoopjax-identify-study-30s.csv")
    system, log = example_robot_log(path)
    names = ["I_h", "I_a", "beta_deg", "viscous", "coulomb"]
    out = pathlib.Path("/tmp/hoopjax-identify-study-out")
    command = [sys.executable, "-m", "hoopjax", "identify", str(path), "--robot",
               str(ROOT / "hoopjax" / "robots" / "gearmotor_hoop.toml"), "--params", ",".join(names),
               "--starts", "1", "--no-progress", "--no-figure", "--no-compile-cache",
               "--out", str(out)]  # fmt: skip
    t0 = time.perf_counter()
    subprocess.run(command, check=True)
    command_wall = time.perf_counter() - t0
    record = json.loads((out / "identify.json").read_text())
    start = system  # the example robot's values: what the command starts from
    timings = {}
    for label, cls in (("forward", ShootingProblem), ("differences", DifferenceJacobian)):
        engine.ShootingProblem = cls  # the engine builds its problems from this name
        try:
            identify(start, HOOP, [log], names, starts=1)  # compile
            t0 = time.perf_counter()
            result = identify(start, HOOP, [log], names, starts=1)
            timings[label] = {"wall_s": time.perf_counter() - t0, "iterations": result.iterations,
                              "cost": result.cost}  # fmt: skip
        finally:
            engine.ShootingProblem = ShootingProblem
    return {
        "log": "30 s at 200 Hz (6001 rows), the example robot, 5 parameters",
        "command_wall_s_with_compilation": command_wall,
        "command_fit_wall_s": record["wall_time_s"],
        "fit_forward_mode_s": timings["forward"]["wall_s"],
        "fit_central_differences_s": timings["differences"]["wall_s"],
        "speedup": timings["differences"]["wall_s"] / timings["forward"]["wall_s"],
        "iterations": {k: v["iterations"] for k, v in timings.items()},
        "cost": {k: v["cost"] for k, v in timings.items()},
        "estimates": {k: v["value"] for k, v in record["parameters"].items()},
    }


def main() -> int:
    seeds = int(sys.argv[1]) if len(sys.argv) > 1 else 50
    parts = sys.argv[2].split(",") if len(sys.argv) > 2 else ["speed", "coverage", "coverage_dithered"]
    runs = {"speed": speed, "coverage": lambda: coverage(seeds),
            "coverage_dithered": lambda: coverage(seeds, dither=DITHER)}  # fmt: skip
    result = json.loads(OUT.read_text()) if OUT.exists() else {}
    for part in parts:  # the others keep their record
        result[part] = runs[part]()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
