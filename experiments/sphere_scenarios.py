"""The sphere's three scenarios with the geometric PID, and going to a point with the LQI: figures
``docs/figures/sphere_<scenario>.png`` (path, error, torques, pendulum tilt) and their numbers in
``docs/results/sphere_scenarios.json`` (docs/sphere.md). Float64, the defaults of
:func:`hoopjax.plants.sphere.scenarios.scenario` (nominal robot, 10 deg rising along 30 deg,
dt = 2.5 ms, 60 s). About a minute on two CPU cores.
"""

from __future__ import annotations

import json
import math
import pathlib

import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)

from hoopjax.plants.sphere import plots, scenarios  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
RESULTS = ROOT / "docs" / "results" / "sphere_scenarios.json"


def main() -> None:
    record = {}
    for name, controller in [(n, "pid") for n in scenarios.SCENARIOS] + [("go_to_point", "lqi")]:
        sc = scenarios.scenario(name, controller=controller)
        trajectory = sc.run(dtype=jnp.float64)
        m = trajectory.metrics
        error = np.linalg.norm(np.asarray(trajectory.states.p) - np.asarray(trajectory.o_ref), axis=-1)
        tilt = plots.tilt_deg(trajectory.states.q_a, sc.system.plant.beta, sc.system.plant.psi)
        key = name if controller == "pid" else f"{name}_{controller}"
        record[key] = {
            "status": int(m.status),
            "final_error_m": float(error[-1]),
            "max_error_last_10s_m": float(np.max(error[-round(10.0 / sc.dt) :])),
            "settling_time_s": float(m.settling_time) if math.isfinite(float(m.settling_time)) else None,
            "max_abs_tau_Nm": float(m.max_abs_tau),
            "max_tilt_deg": float(np.max(tilt)),
        }
        fig = plots.draw_trajectory(trajectory, name=name, **sc.describe())
        fig.savefig(ROOT / "docs" / "figures" / f"sphere_{key}.png", dpi=90)
        print(key, record[key])
    RESULTS.write_text(json.dumps(record, indent=1) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
