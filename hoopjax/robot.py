"""A robot's hardware as one description: command-line flags and robot/motor TOML files.

A robot file holds the same settings as the hardware flags, every key spelled with
underscores (the flag ``--torque-limit`` is the key ``torque_limit``; the older hyphenated
spelling is still read, with a warning). Flags given on the command line override the file:

.. code-block:: toml

    model = "hoop"               # --model: the registered plant
    actuator = "pendulum"        # --actuator
    torque_limit = 10.0          # --torque-limit, N m
    smooth_limit = false         # --smooth-limit
    control_rate = 100.0         # --control-rate, Hz
    delay = 1                    # --delay, control periods
    encoder_counts = 4096        # --encoder-counts, per revolution
    velocity = "estimated"       # --velocity: measured | estimated
    velocity_filter = 0.005      # --velocity-filter, s

    [plant]                      # the robot as modelled: the controller's nominal model and
    m_a = 3.28                   # the centre of a sweep's box (SI units; --plant then sets
                                 # how simulate's true plant differs from it)

    [noise]                      # --noise: standard deviations, SI units
    o = 0.0005

    [friction]                   # --friction
    viscous = 0.01

    [motor]                      # --motor FILE: a DC gear motor (hoopjax.actuators.MOTOR_FIELDS)
    resistance = 0.299

:func:`resolve` turns the merged settings into a
:class:`~hoopjax.simulation.Hardware` for a given plant step, and
:func:`describe` into the JSON-ready record every output carries.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import warnings

from hoopjax import plants
from hoopjax.actuators import MOTOR_FIELDS, DCMotor, TorqueSource
from hoopjax.core import ClosedLoop, Hardware, Timing, sampled, validate_system
from hoopjax.sensors import VELOCITY_MODES, Sensors

SCALAR_KEYS = {
    "model": str,
    "actuator": str,
    "torque_limit": float,
    "smooth_limit": bool,
    "control_rate": float,
    "delay": int,
    "encoder_counts": int,
    "velocity": str,
    "velocity_filter": float,
}
#: Hz; a faster controller would need a plant step below 10 microseconds.
MAX_CONTROL_RATE = 1e5
TABLE_NAMES = ("plant", "noise", "friction", "motor")


def tables(model: str | None = None) -> dict:
    """The keys each table of a robot file of ``model`` (default: the default plant) takes:
    [plant], [noise] and [friction] from the plant's defaults, [motor] the DC motor's."""
    defaults = plants.load(model or plants.DEFAULT_PLANT).defaults
    return {
        "plant": tuple(defaults.PARAMETER_UNITS),
        "noise": tuple(defaults.NOISE_CHANNELS),
        "friction": tuple(defaults.FRICTION_FIELDS),
        "motor": tuple(MOTOR_FIELDS),
    }


def actuators(model: str | None = None) -> tuple:
    """The actuator presets of ``model`` (default: the default plant)."""
    return tuple(plants.load(model or plants.DEFAULT_PLANT).defaults.ACTUATORS)


@dataclasses.dataclass(frozen=True)
class RobotSettings:
    """The hardware settings, each None where not given (then the ideal default holds)."""

    model: str | None = None  #: the registered plant the file describes
    actuator: str | None = None
    torque_limit: float | None = None
    smooth_limit: bool | None = None
    control_rate: float | None = None
    delay: int | None = None
    encoder_counts: float | None = None
    velocity: str | None = None
    velocity_filter: float | None = None
    plant: dict | None = None
    noise: dict | None = None
    friction: dict | None = None
    motor: dict | None = None
    robot_file: str | None = None  #: where the settings came from (recorded in every output)
    motor_file: str | None = None

    def merged(self, override: RobotSettings) -> RobotSettings:
        """These settings with every field that ``override`` gives replaced."""
        changes = {f.name: getattr(override, f.name) for f in dataclasses.fields(self)}
        return dataclasses.replace(self, **{k: v for k, v in changes.items() if v is not None})


def _read_toml(path, what: str) -> dict:
    import tomllib

    path = pathlib.Path(path)
    if path.is_dir():
        raise ValueError(f"{what} {str(path)!r} is a directory, not a TOML file")
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"cannot read {what} {str(path)!r}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        where = f"byte {exc.start}"
        raise ValueError(f"{what} {str(path)!r} is not UTF-8 text ({where}), as TOML must be") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{what} {str(path)!r} is not valid TOML: {exc}") from None


def _number(where: str, value, kind=float):
    if kind is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{where} must be true or false, got {value!r}")
        return value
    if kind is str:
        if not isinstance(value, str):
            raise ValueError(f"{where} must be a string, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{where} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{where} must be finite, got {value!r}")
    if kind is int:
        if float(value) != int(value):
            raise ValueError(f"{where} must be a whole number, got {value!r}")
        return int(value)
    return float(value)


def _table(where: str, table, known) -> dict:
    if not isinstance(table, dict):
        raise ValueError(f"{where} must be a table of name = value, got {table!r}")
    unknown = sorted(set(table) - set(known))
    if unknown:
        raise ValueError(f"{where}: unknown key {unknown[0]!r}; known: {', '.join(known)}")
    return {k: _number(f"{where}.{k}", v) for k, v in table.items()}


def check_setting(key: str, value, where: str, model: str | None = None) -> None:
    """The one check of each scalar setting, for a robot file and a flag alike (ValueError);
    ``model``: the plant the settings are of (default: the default plant)."""
    if value is None:
        return
    if key in ("torque_limit", "control_rate") and not (math.isfinite(value) and value > 0):
        raise ValueError(f"{where} must be positive and finite, got {value:g}")
    if key == "control_rate" and value > MAX_CONTROL_RATE:
        raise ValueError(
            f"{where} {value:g} Hz is above {MAX_CONTROL_RATE:g} Hz: the plant step would have to be "
            f"below {1 / MAX_CONTROL_RATE:g} s (give the rate in Hz)"
        )
    if key == "delay" and value < 0:
        raise ValueError(f"{where} must be a non-negative whole number of periods, got {value}")
    if key == "encoder_counts" and not (math.isfinite(value) and value >= 1 and value % 1 == 0):
        raise ValueError(
            f"{where} must be a whole number of counts per revolution (at least 1), got {value:g}"
        )
    if key == "velocity_filter" and not (math.isfinite(value) and value >= 0):
        raise ValueError(f"{where} must be non-negative and finite, got {value:g}")
    if key == "actuator" and value not in actuators(model):
        raise ValueError(f"{where} must be one of {', '.join(actuators(model))}, got {value!r}")
    if key == "velocity" and value not in VELOCITY_MODES:
        raise ValueError(f"{where} must be one of {', '.join(VELOCITY_MODES)}, got {value!r}")
    if key == "model" and value not in plants.names():
        raise ValueError(f"{where} must be one of {', '.join(plants.names())}, got {value!r}")


def settings_from_dict(data: dict, source: str, model: str | None = None) -> RobotSettings:
    """Settings from a parsed robot file (``source`` names it in errors). Its tables take the
    names of the plant its ``model`` key names, else ``model``, else the default plant's."""
    if "model" in data:
        model = _number(f"{source}: model", data["model"], str)
        check_setting("model", model, f"{source}: model")
    known_tables = tables(model)
    kwargs = {}
    for key, value in data.items():
        name = key.replace("-", "_") if key.replace("-", "_") in SCALAR_KEYS else key
        if name != key:
            if name in data:
                raise ValueError(f"{source}: {key} and {name} are one setting, given twice")
            warnings.warn(f"{source}: write {name} for {key} (every key is spelled with underscores)",
                          UserWarning, 2)  # fmt: skip
        if name in SCALAR_KEYS:
            kwargs[name] = _number(f"{source}: {name}", value, SCALAR_KEYS[name])
            check_setting(name, kwargs[name], f"{source}: {name}", model)
        elif key in known_tables:
            kwargs[key] = _table(f"{source}: [{key}]", value, known_tables[key])
        else:
            known = ", ".join([*SCALAR_KEYS, *(f"[{t}]" for t in TABLE_NAMES)])
            raise ValueError(f"{source}: unknown setting {key!r}; known: {known}")
    return RobotSettings(**kwargs)


def load_robot(path, model: str | None = None) -> RobotSettings:
    """The settings of a robot TOML file (of ``model`` unless the file names its own)."""
    data = _read_toml(path, "robot file")
    if not data:
        warnings.warn(f"robot file {str(path)!r} gives no settings: the ideal loop is used", UserWarning, 2)
    settings = settings_from_dict(data, f"robot file {str(path)!r}", model)
    return dataclasses.replace(settings, robot_file=str(pathlib.Path(path).resolve()))


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, int):
        return str(value)
    return repr(float(value))  # round-trips exactly


def to_toml(settings: RobotSettings, comments: dict | None = None, header: str = "") -> str:
    """The robot file of ``settings`` (what :func:`load_robot` reads back to the same settings);
    ``comments``: key or ``"table.key"`` -> a comment at the end of its line; ``header``: lines
    of comment at the top."""
    comments = comments or {}
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    if lines:
        lines.append("")

    def line(key, value, where):
        note = comments.get(where)
        return f"{key} = {_toml_value(value)}" + (f"  # {note}" if note else "")

    for key in SCALAR_KEYS:
        value = getattr(settings, key)
        if value is not None:
            lines.append(line(key, value, key))
    for table in TABLE_NAMES:
        values = getattr(settings, table)
        if values:
            lines += ["", f"[{table}]"]
            lines += [line(key, value, f"{table}.{key}") for key, value in values.items()]
    return "\n".join(lines) + "\n"


def load_motor(path) -> dict:
    """The ``[motor]`` parameters of a motor TOML file (its top level, or its [motor] table)."""
    data = _read_toml(path, "motor file")
    table = data.get("motor", data) if set(data) <= {"motor"} else data
    if not table:
        raise ValueError(f"motor file {str(path)!r} gives no motor parameters")
    return _table(f"motor file {str(path)!r}", table, tuple(MOTOR_FIELDS))


def resolve(settings: RobotSettings, dt: float) -> Hardware:
    """The :class:`Hardware` these settings describe, for plant step ``dt`` (s)."""
    s = settings
    smooth = bool(s.smooth_limit)
    if s.motor is not None:
        missing = [k for k in MOTOR_FIELDS if k not in s.motor]
        if missing:
            warnings.warn(
                f"motor: {', '.join(missing)} not given; using the example motor's values "
                f"({', '.join(f'{k} = {getattr(DCMotor(), k):g}' for k in missing)})",
                UserWarning,
                stacklevel=2,
            )
        motor = DCMotor.from_dict(s.motor, smooth=smooth)
        actuator = dataclasses.replace(motor, tau_max=s.torque_limit)
    else:
        if smooth and s.torque_limit is None:
            warnings.warn(
                "--smooth-limit has no limit to smooth: give --torque-limit or a motor", UserWarning, 2
            )
        actuator = TorqueSource(tau_max=s.torque_limit, smooth=smooth)
    timing = Timing()
    if s.control_rate is not None:
        timing = sampled(s.control_rate, dt, s.delay or 0)
    elif s.delay:
        raise ValueError("a delay needs a control rate (--control-rate)")
    sensors = None
    wants_sensors = s.noise or s.encoder_counts is not None or s.velocity not in (None, "measured")
    if s.velocity is not None and s.velocity not in VELOCITY_MODES:
        raise ValueError(f"velocity must be one of {', '.join(VELOCITY_MODES)}, got {s.velocity!r}")
    if s.velocity_filter is not None and s.velocity != "estimated":
        raise ValueError("a velocity filter needs velocity = estimated (--velocity estimated)")
    plant = plants.load(s.model or plants.DEFAULT_PLANT)
    if wants_sensors:
        sensors = Sensors(
            noise=plant.Noise(**s.noise) if s.noise else None,
            encoder_counts=s.encoder_counts,
            velocity=s.velocity or "measured",
            filter_time=s.velocity_filter or 0.0,
        )
    friction = plant.Friction(**s.friction) if s.friction else None
    hardware = Hardware(actuator=actuator, sensors=sensors, friction=friction, timing=timing)
    # Checked on the plant's nominal case under its nominal controller.
    distribution = plant.distributions.box()
    centre = distribution.nominal_case()
    system = ClosedLoop(
        plant=centre.plant, controller=distribution.nominal_controller(), reference=distribution.reference()
    )
    validate_system(system.with_hardware(hardware), dt)
    return hardware


def describe(settings: RobotSettings, hardware: Hardware, dt: float) -> dict:
    """The resolved hardware as a JSON-ready dict (what every output records)."""
    a = hardware.actuator
    if isinstance(a, DCMotor):
        actuator = {"type": "dc_motor", **{k: float(getattr(a, k)) for k in MOTOR_FIELDS}}
    else:
        actuator = {"type": "torque_source"}
    actuator["torque_limit"] = None if a.tau_max is None else float(a.tau_max)
    actuator["smooth_limit"] = bool(a.smooth)
    t = hardware.timing
    sensors = hardware.sensors
    return {
        "actuator": actuator,
        "control_rate_hz": None if not t.sampled else 1.0 / (t.period_steps * dt),
        "delay_periods": t.delay,
        "sensors": None
        if sensors is None
        else {
            "noise": None
            if sensors.noise is None
            else {k: float(v) for k, v in sensors.noise._asdict().items()},
            "encoder_counts": None if sensors.encoder_counts is None else float(sensors.encoder_counts),
            "velocity": sensors.velocity,
            "velocity_filter_s": float(sensors.filter_time),
        },
        "friction": None if hardware.friction is None else {k: float(v) for k, v in
                                                             dataclasses.asdict(hardware.friction).items()},
        "nominal_overrides": dict(settings.plant or {}),
        "robot_file": settings.robot_file,
        "motor_file": settings.motor_file,
    }  # fmt: skip
