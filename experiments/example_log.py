"""The example log shipped with hoopjax: the example robot's own log, made by hoopjax.

The example robot (hoopjax/robots/gearmotor_hoop.toml: 200 Hz, one period of delay, DC motor,
4096-count encoders, IMU noise, estimated velocities, friction) runs the paper's fixed-point
scenario for 10 s from the paper's initial state, on the robot as its file describes it. The log
holds one row per control instant: the torque command the motor driver held from that instant
(``tau``, N m) and what the controller measured there (``o``, ``omega``, ``theta_a``,
``omega_a``: encoder counts, noise and the velocity filter included), as a robot's own logger
would record them: hoopjax/robots/gearmotor_hoop_log.csv (docs/identification.md).

    python experiments/example_log.py
"""

from __future__ import annotations

import pathlib

import jax
import numpy as np

from hoopjax import robot
from hoopjax.export import control_instants
from hoopjax.logs import write_log
from hoopjax.plants.hoop.scenarios import paper_scenario
from hoopjax.simulation import step_for_rate

ROOT = pathlib.Path(__file__).resolve().parent.parent
ROBOT = ROOT / "hoopjax" / "robots" / "gearmotor_hoop.toml"
LOG = ROOT / "hoopjax" / "robots" / "gearmotor_hoop_log.csv"
T = 10.0


def main() -> int:
    jax.config.update("jax_enable_x64", True)
    settings = robot.load_robot(ROBOT)
    dt = step_for_rate(settings.control_rate, 1e-3)
    hardware = robot.resolve(settings, dt)
    scenario = paper_scenario(
        "fixed_point", plant_scale=1.0, actuator=settings.actuator, nominal_overrides=settings.plant,
        hardware=hardware, T=T, dt=dt,
    )  # fmt: skip
    trajectory = scenario.run(dtype="float64", seed=0)
    t, ys, _ = control_instants(scenario.system, trajectory, dt, seed=0)
    steps = np.arange(0, trajectory.t.shape[0] - 1, hardware.timing.period_steps)
    command = np.asarray(trajectory.command)[steps]
    names = ("o", "omega", "theta_a", "omega_a")
    columns = {"tau": command, **{name: ys[:, i] for i, name in enumerate(names)}}
    comment = (
        f"made by experiments/example_log.py: {ROBOT.name}, fixed point, {T:g} s, "
        f"t s, tau N m, o m, omega rad/s, theta_a rad, omega_a rad/s"
    )
    write_log(LOG, t, columns, comment=comment)
    print(f"wrote {LOG} ({t.shape[0]} rows)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
