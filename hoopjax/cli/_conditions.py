"""``hoopjax conditions``: gains against the paper's conditions (kICond) and (kpCond)."""

from __future__ import annotations

import math

from hoopjax.cli._errors import UsageError, warn
from hoopjax.cli._hardware import robot_file_settings
from hoopjax.cli._parse import parse_gains
from hoopjax.cli._problem import (
    add_actuator_option,
    add_gains_option,
    add_model_option,
    nominal_model,
    plant_package,
)


def register(sub, helpers) -> None:
    p = sub.add_parser(
        "conditions",
        help="check gains against the paper's conditions (kICond), (kpCond); exit 0 if they hold, 1 if not",
    )
    add_model_option(p)
    add_gains_option(p, required=True)
    add_actuator_option(p, helpers.defaults)
    p.add_argument(
        "--robot", default=None, metavar="FILE.toml",
        help="judge the gains on this robot's model (its [plant] and actuator; default: the paper's)",
    )  # fmt: skip
    p.add_argument("--delta", type=float, default=None, help="override delta (default 1 - I_min/I_max)")
    p.add_argument("--mu", type=float, default=None, help="override mu (default from the Corollary)")
    p.add_argument("--kappa", type=float, default=None, help="override kappa (default 1.5/mu)")
    p.add_argument(
        "--r", type=float, default=None, help="override the r in k1, k2 (default the robot's radius)"
    )
    p.add_argument("--kx", type=float, default=100.0, help="actuator speed bound k_X in mu (default 100)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=run)


def run(args) -> int:
    import json

    from hoopjax import robot
    from hoopjax.core.conditions import bounds

    gains = parse_gains(args.gains)
    settings = robot_file_settings(args).merged(robot.RobotSettings(model=args.model, actuator=args.actuator))
    plant = plant_package(settings)
    default_constants = plant.conditions.default_constants
    nominal = nominal_model(settings)
    for name in ("kp", "kd", "ki"):
        if getattr(gains, name) <= 0:
            raise UsageError(f"--gains: {name} must be positive, got {getattr(gains, name):g}")
    for name in ("delta", "mu", "kappa", "r", "kx"):
        value = getattr(args, name)
        if value is not None and not math.isfinite(value):
            raise UsageError(f"--{name} must be finite, got {value}")
    if args.delta is not None and not 0 <= args.delta < 1:
        raise UsageError(f"--delta must be in [0, 1), got {args.delta:g}")
    for name in ("mu", "kappa", "r", "kx"):
        value = getattr(args, name)
        if value is not None and value <= 0:
            raise UsageError(f"--{name} must be positive, got {value:g}")
    import jax

    with jax.enable_x64(True):  # report the bounds in double precision
        c = default_constants(nominal, kx=args.kx, delta=args.delta, mu=args.mu, kappa=args.kappa, r=args.r)
        as_f64 = jax.tree_util.tree_map(
            lambda x: jax.numpy.asarray(x, "float64"), gains
        )  # overflow gives inf
        b = jax.tree_util.tree_map(float, bounds(as_f64, c))
        c = jax.tree_util.tree_map(float, c)
    result = {
        "model": {
            **nominal.as_dict(),
            "actuator": settings.actuator or plant.defaults.ACTUATORS[0],
            "robot_file": settings.robot_file,
            "name": plant.NAME,
        },
        "constants": {k: float(v) for k, v in c._asdict().items()},
        "k1": float(b.k1),
        "k2": float(b.k2),
        "ki_max": float(b.ki_max),
        "kp_min": float(b.kp_min),
        "satisfied": bool(b.satisfied),
    }
    overflowed = sorted(k for k, v in {**result, **result["constants"]}.items()
                        if isinstance(v, float) and not math.isfinite(v))  # fmt: skip
    if overflowed:
        raise UsageError(
            f"the gains or constants are too large: {', '.join(overflowed)} overflow double precision"
        )
    kappa = result["constants"]["kappa"]
    mu = result["constants"]["mu"]
    if not 1.0 / mu < kappa < 2.0 / mu:
        warn(f"kappa = {kappa:g} is outside the Corollary's interval (1/mu, 2/mu) = ({1 / mu:g}, {2 / mu:g})")
    # Exit 0 when both conditions hold and 1 when they do not, so scripts can test the gains.
    code = 0 if result["satisfied"] else 1
    if args.json:
        print(json.dumps(result, allow_nan=False))
        return code
    ok = lambda flag: "holds" if flag else "FAILS"  # noqa: E731
    print(
        f"constants: delta = {result['constants']['delta']:.6g}, mu = {mu:.6g}, kappa = {kappa:.6g}, "
        f"r = {result['constants']['r']:.6g}"
    )
    print(f"(kICond)  0 < k_I = {gains.ki:g} < k_d^3 (1 - delta^2)/mu = {result['ki_max']:.6g}: "
          f"{ok(0 < gains.ki < result['ki_max'])}")  # fmt: skip
    print(f"(kpCond)  k_p = {gains.kp:g} > max(k1 = {result['k1']:.6g}, k2 = {result['k2']:.6g}, "
          f"2 kappa k_d^2 = {2 * kappa * gains.kd**2:.6g}) = {result['kp_min']:.6g}: "
          f"{ok(gains.kp > result['kp_min'])}")  # fmt: skip
    print(f"satisfied: {result['satisfied']}")
    return code
