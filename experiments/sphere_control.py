"""The sphere's regularized geometric PID: where it tracks and where it stops (docs/sphere.md).

Runs, in float64 with the paper's gains (16, 7, 4), dt = 2.5 ms, from rest at (-start, 0) m to the
origin:

- eight directions psi of a 10 deg incline, 3 m away, 60 s: the error at 40, 50 and 60 s, the
  peak torque, the pendulum's peak height and its final speed;
- the true plant's masses and inertias scaled (0.7 to 1.5), on 10 and 20 deg, from 2 and 3 m, in
  the plane (psi = 0) and off it (psi = 45 deg), 40 s; with the hoop's own controller on the
  hoop in the same planar cases (the two agree: in the plane the sphere's law is the hoop's), and
  the sphere's LQI in every case;
- the gain conditions' constants and bounds at the nominal sphere, and where the connection
  term's supremum lies.

Writes ``docs/results/sphere_control.json``. About two minutes on two CPU cores.
"""

from __future__ import annotations

import itertools
import json
import pathlib
import time

import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)

import hoopjax as hj  # noqa: E402
from hoopjax.core import ClosedLoop, Gains, fixed_point, rollout  # noqa: E402
from hoopjax.core.conditions import bounds  # noqa: E402
from hoopjax.plants.hoop import GeometricPID, Hoop  # noqa: E402
from hoopjax.plants.sphere import Sphere, SphereParams, SpherePID, SphereState  # noqa: E402
from hoopjax.plants.sphere import conditions as sphere_conditions  # noqa: E402
from hoopjax.plants.sphere import lqi as sphere_lqi  # noqa: E402

OUT = pathlib.Path(__file__).resolve().parent.parent / "docs" / "results" / "sphere_control.json"
DT = 2.5e-3
NOMINAL = jax.tree_util.tree_map(jnp.float64, SphereParams())
GAINS = jax.tree_util.tree_map(jnp.float64, Gains())


def sphere_run(scale, beta, psi, start, n_steps, controller=None):
    plant = Sphere(params=NOMINAL.scaled(scale), beta=beta, psi=psi)
    controller = SpherePID(GAINS, NOMINAL) if controller is None else controller
    system = ClosedLoop(plant=plant, controller=controller, reference=fixed_point(jnp.zeros(2)))
    one = jnp.asarray([1.0, 0.0, 0.0, 0.0])
    x0 = SphereState(jnp.stack([-start, 0.0 * start]), one, one, jnp.zeros(3), jnp.zeros(3))
    trajectory, m = rollout(system, x0, DT, n_steps=n_steps)
    error = jnp.linalg.norm(trajectory.states.p, axis=-1)
    return m, error, trajectory.states.omega_a[-1]


def hoop_run(scale, beta, start, n_steps):
    nominal = jax.tree_util.tree_map(jnp.float64, hj.pendulum())
    system = ClosedLoop(
        plant=Hoop(params=nominal.scaled(scale), beta=beta),
        controller=GeometricPID(GAINS, nominal),
        reference=fixed_point(jnp.float64(0.0)),
    )
    _, m = rollout(system, hj.State(-start, 0.0 * start, 0.0 * start, 0.0 * start, 0.0 * start), DT,
                   n_steps=n_steps, record=False)  # fmt: skip
    return m


def main() -> None:
    t0 = time.perf_counter()
    record: dict = {"gains": [16.0, 7.0, 4.0], "dt": DT}

    psi = jnp.radians(jnp.arange(8) * 45.0)
    n = round(60.0 / DT)
    run = jax.jit(jax.vmap(lambda p: sphere_run(1.0, jnp.radians(10.0), p, 3.0, n)))
    m, error, omega_a = run(psi)
    at = [round(t / DT) for t in (40.0, 50.0, 60.0)]
    record["directions"] = [
        {
            "psi_deg": float(np.degrees(psi[i])),
            "status": int(m.status[i]),
            "error_m": {f"{t:g}s": float(error[i, k]) for t, k in zip((40, 50, 60), at, strict=True)},
            "max_abs_tau_Nm": float(m.max_abs_tau[i]),
            "max_excursion": float(m.max_excursion[i]),
            "final_pendulum_speed_rad_s": float(jnp.linalg.norm(omega_a[i])),
        }
        for i in range(psi.shape[0])
    ]

    cases = list(itertools.product((0.7, 1.0, 1.1, 1.2, 1.5), (10.0, 20.0), (2.0, 3.0), (0.0, 45.0)))
    s, b, st, ps = (jnp.asarray(v) for v in zip(*cases, strict=True))
    n = round(40.0 / DT)

    def case(scale, beta_deg, start, psi_deg):
        return sphere_run(scale, jnp.radians(beta_deg), jnp.radians(psi_deg), start, n)

    m, _, _ = jax.jit(jax.vmap(case))(s, b, st, ps)
    design = jax.tree_util.tree_map(jnp.float64, sphere_lqi(NOMINAL))

    def lqi_case(scale, beta_deg, start, psi_deg):
        return sphere_run(scale, jnp.radians(beta_deg), jnp.radians(psi_deg), start, n, design)

    m_lqi, _, _ = jax.jit(jax.vmap(lqi_case))(s, b, st, ps)
    planar = [i for i, c in enumerate(cases) if c[3] == 0.0]
    hoop = jax.jit(jax.vmap(lambda a, c, d: hoop_run(a, jnp.radians(c), d, n)))(
        s[jnp.asarray(planar)], b[jnp.asarray(planar)], st[jnp.asarray(planar)]
    )
    hoop_final = dict(zip(planar, np.asarray(hoop.final_abs_error), strict=True))
    hoop_tau = dict(zip(planar, np.asarray(hoop.max_abs_tau), strict=True))
    hoop_status = dict(zip(planar, np.asarray(hoop.status), strict=True))
    record["mismatch"] = [
        {
            "scale": c[0], "beta_deg": c[1], "start_m": c[2], "psi_deg": c[3],
            "status": int(m.status[i]), "final_error_m": float(m.final_abs_error[i]),
            "max_abs_tau_Nm": float(m.max_abs_tau[i]), "max_excursion": float(m.max_excursion[i]),
            "lqi_status": int(m_lqi.status[i]), "lqi_final_error_m": float(m_lqi.final_abs_error[i]),
            "lqi_max_abs_tau_Nm": float(m_lqi.max_abs_tau[i]),
            **({"hoop_status": int(hoop_status[i]), "hoop_final_error_m": float(hoop_final[i]),
                "hoop_max_abs_tau_Nm": float(hoop_tau[i])} if i in hoop_final else {}),
        }
        for i, c in enumerate(cases)
    ]  # fmt: skip

    c = sphere_conditions.default_constants(NOMINAL)
    bd = bounds(GAINS, c)
    lam_min, lam_max, sup = sphere_conditions.metric_extremes(NOMINAL)
    finer = sphere_conditions.metric_extremes(NOMINAL, tilts=361, spins=144, n_directions=2048)
    hoop64 = jax.tree_util.tree_map(jnp.float64, hj.pendulum())
    hoop_bounds = bounds(GAINS, hj.conditions.default_constants(hoop64))
    record["conditions"] = {
        "finer_grid": {"tilts": 361, "spins": 144, "directions": 2048 + 3,
                       "lambda_min_kg_m2": float(finer[0]), "lambda_max_kg_m2": float(finer[1]),
                       "sup_connection": float(finer[2])},
        "hoop_ki_max": float(hoop_bounds.ki_max), "hoop_kp_min": float(hoop_bounds.kp_min),
        "constants": {k: float(v) for k, v in c._asdict().items()},
        "lambda_min_kg_m2": float(lam_min), "lambda_max_kg_m2": float(lam_max), "sup_connection": float(sup),
        "ki_max": float(bd.ki_max), "kp_min": float(bd.kp_min), "satisfied": bool(bd.satisfied),
        "hoop_constants": {k: float(v) for k, v in hj.conditions.default_constants(
            jax.tree_util.tree_map(jnp.float64, hj.pendulum()))._asdict().items()},
    }  # fmt: skip
    record["seconds"] = time.perf_counter() - t0
    OUT.write_text(json.dumps(record, indent=1) + "\n")

    print("| psi (deg) | status | error at 40 / 50 / 60 s (mm) | peak torque (N m) | peak height "
          "| final pendulum speed (rad/s) |\n|---|---|---|---|---|---|")  # fmt: skip
    for d in record["directions"]:
        e = {k: v * 1e3 for k, v in d["error_m"].items()}
        print(f"| {d['psi_deg']:g} | {d['status']} | {e['40s']:.2f} / {e['50s']:.2f} / {e['60s']:.3f} "
              f"| {d['max_abs_tau_Nm']:.1f} | {d['max_excursion']:.2f} "
              f"| {d['final_pendulum_speed_rad_s']:.3f} |")  # fmt: skip
    print("\n| scale | beta (deg) | start (m) | psi (deg) | PID: status, final error (m), peak torque (N m) "
          "| hoop PID: status, final error (m) | LQI: status, final error (m), peak torque (N m) |"
          "\n|---|---|---|---|---|---|---|")  # fmt: skip
    for d in record["mismatch"]:
        hoop = f"{d['hoop_status']}, {d['hoop_final_error_m']:.3g}" if "hoop_status" in d else ""
        print(f"| {d['scale']:g} | {d['beta_deg']:g} | {d['start_m']:g} | {d['psi_deg']:g} "
              f"| {d['status']}, {d['final_error_m']:.3g}, {d['max_abs_tau_Nm']:.3g} | {hoop} "
              f"| {d['lqi_status']}, {d['lqi_final_error_m']:.3g}, "
              f"{d['lqi_max_abs_tau_Nm']:.3g} |")  # fmt: skip
    print(json.dumps(record["conditions"], indent=1))
    print(f"{record['seconds']:.0f} s; wrote {OUT}")


if __name__ == "__main__":
    main()
