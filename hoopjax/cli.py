"""The ``hoopjax`` command line: thin wrappers around the library.

Bad input ends with one line on stderr and exit status 2; warnings are one
line each. Every subcommand defaults to the paper's settings.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import pathlib
import re
import sys
import warnings

from hoopjax._devices import MAX_CPU_DEVICES
from hoopjax.plants.hoop.defaults import (
    ACTUATORS,
    PAPER_BETA_DEG,
    PAPER_DT,
    PAPER_GAINS,
    PAPER_PLANT_SCALE,
    PAPER_T,
    SCENARIOS,
    SWEEP_BETA_DEG,
    SWEEP_DT,
    SWEEP_SPREAD,
    SWEEP_T,
)

#: The paper's gains as the command line writes them.
GAINS_TEXT = ",".join(f"{k:g}" for k in PAPER_GAINS)

EXIT_USAGE = 2


class UsageError(Exception):
    """Bad command-line input: reported as one line, exit status 2."""

    def __init__(self, message: str, prog: str | None = None):
        super().__init__(message)
        self.prog = prog


class _Parser(argparse.ArgumentParser):
    """One-line errors, and no abbreviated flags: ``--n`` is never taken for ``--noise``."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message):  # one line, not usage + message
        if "expected one argument" in message:
            message += " (for a value that starts with '-', write --flag=VALUE, e.g. --gains=-16,7,4)"
        raise UsageError(message, prog=self.prog)


def parse_floats(text: str, count: int, what: str) -> list[float]:
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != count:
        raise UsageError(f"{what} needs {count} comma-separated numbers, got {text!r}")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise UsageError(f"{what} needs {count} comma-separated numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise UsageError(f"{what} must be finite, got {text!r}")
    return values


def parse_gains(text: str):
    from hoopjax.control import Gains

    kp, kd, ki = parse_floats(text, 3, "--gains kp,kd,ki")
    return Gains(kp=kp, kd=kd, ki=ki)


def parse_pairs(text: str | None, flag: str, known) -> dict:
    """``name=value,name=value`` into a dict of floats (names from ``known``)."""
    if not text:
        return {}
    values = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise UsageError(f"{flag} takes name=value pairs separated by commas, got {item!r}")
        if key not in known:
            raise UsageError(f"{flag}: unknown parameter {key!r}; known: {', '.join(known)}")
        if key in values:
            raise UsageError(f"{flag}: {key} is given twice ({text!r})")
        try:
            values[key] = float(value)
        except ValueError:
            raise UsageError(f"{flag}: {key} needs a number, got {value.strip()!r}") from None
        if not math.isfinite(values[key]):
            raise UsageError(f"{flag}: {key} must be finite, got {value.strip()!r}")
    return values


def parse_plant(text: str | None) -> dict:
    from hoopjax.model import PARAM_FIELDS

    return parse_pairs(text, "--plant", PARAM_FIELDS)


def _add_hardware_options(p: argparse.ArgumentParser) -> None:
    """The robot's hardware (each off by default: the paper's ideal loop)."""
    g = p.add_argument_group("hardware (default: unlimited ideal actuator, exact state, continuous control)")
    g.add_argument(
        "--robot",
        metavar="FILE.toml",
        default=None,
        help="robot TOML file with any of the settings below; flags override it (default: none)",
    )
    g.add_argument(
        "--motor",
        metavar="FILE.toml",
        default=None,
        help="DC gear motor TOML file (default: an ideal torque source)",
    )
    g.add_argument(
        "--torque-limit",
        metavar="NM",
        type=float,
        default=None,
        help="|torque command| limit, N m (default none)",
    )
    g.add_argument(
        "--smooth-limit", action="store_true", default=None, help="tanh instead of a hard clip at the limits"
    )
    g.add_argument(
        "--control-rate",
        metavar="HZ",
        type=float,
        default=None,
        help="sampled controller rate, Hz (default continuous)",
    )
    g.add_argument(
        "--delay",
        metavar="PERIODS",
        type=int,
        default=None,
        help="latency in whole control periods (default 0)",
    )
    g.add_argument(
        "--noise",
        metavar="CH=STD,...",
        default=None,
        help="sensor noise std: o=M,omega=RAD/S,theta_a=RAD,omega_a=RAD/S "
        "(default none; needs --control-rate)",
    )
    g.add_argument(
        "--encoder-counts",
        metavar="N",
        type=float,
        default=None,
        help="encoder counts per revolution (default exact; needs --control-rate)",
    )
    g.add_argument(
        "--velocity",
        choices=("measured", "estimated"),
        default=None,
        help="velocities measured, or estimated from the encoder angles (default measured; "
        "estimated needs --control-rate)",
    )
    g.add_argument(
        "--velocity-filter",
        metavar="S",
        type=float,
        default=None,
        help="estimator filter time constant, s (default 0)",
    )
    g.add_argument(
        "--friction", metavar="NAME=VALUE,...", default=None,
        help="joint friction and rolling resistance: viscous=N*M*S/RAD,coulomb=N*M,rolling=C_RR "
        "(default none)",
    )  # fmt: skip


#: Hz; a faster controller would need a plant step below 10 microseconds.
MAX_CONTROL_RATE = 1e5


def hardware_settings(args):
    """The merged robot settings of the command line (robot file, then flags)."""
    from hoopjax import robot

    settings = robot.load_robot(args.robot) if args.robot else robot.RobotSettings()
    flags = robot.RobotSettings(
        actuator=getattr(args, "actuator", None),
        torque_limit=args.torque_limit,
        smooth_limit=args.smooth_limit,
        control_rate=args.control_rate,
        delay=args.delay,
        encoder_counts=args.encoder_counts,
        velocity=args.velocity,
        velocity_filter=args.velocity_filter,
        noise=parse_pairs(args.noise, "--noise", robot.TABLES["noise"]) or None,
        friction=parse_pairs(args.friction, "--friction", robot.TABLES["friction"]) or None,
        motor=robot.load_motor(args.motor) if args.motor else None,
        motor_file=str(pathlib.Path(args.motor).resolve()) if args.motor else None,
    )
    if args.delay is not None and args.delay < 0:
        raise UsageError(f"--delay must be a non-negative whole number of periods, got {args.delay}")
    for name in ("torque_limit", "control_rate"):
        value = getattr(args, name)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise UsageError(f"--{name.replace('_', '-')} must be positive and finite, got {value:g}")
    if args.control_rate is not None and args.control_rate > MAX_CONTROL_RATE:
        raise UsageError(
            f"--control-rate {args.control_rate:g} Hz is above {MAX_CONTROL_RATE:g} Hz: the plant step would "
            f"have to be below {1 / MAX_CONTROL_RATE:g} s (give the rate in Hz)"
        )
    if args.encoder_counts is not None and not (
        math.isfinite(args.encoder_counts) and args.encoder_counts >= 1 and args.encoder_counts % 1 == 0
    ):
        raise UsageError(
            f"--encoder-counts must be a whole number of counts per revolution (at least 1), "
            f"got {args.encoder_counts:g}"
        )
    if args.velocity_filter is not None and not (
        math.isfinite(args.velocity_filter) and args.velocity_filter >= 0
    ):
        raise UsageError(f"--velocity-filter must be non-negative and finite, got {args.velocity_filter:g}")
    return settings.merged(flags)


def resolve_hardware(args, dt_default: float):
    """(settings, Hardware, dt) for the command line; dt divides the control period when a rate is set."""
    from hoopjax import robot
    from hoopjax.simulation import step_for_rate

    settings = hardware_settings(args)
    dt = args.dt
    if dt is None:
        dt = dt_default if settings.control_rate is None else step_for_rate(settings.control_rate, dt_default)
    if not (math.isfinite(dt) and dt > 0):
        raise UsageError(f"dt must be positive, got {dt:g}")
    return settings, robot.resolve(settings, dt), dt


def _nominal(settings):
    """The controller's model: the actuator preset with the robot file's [plant] values."""
    from hoopjax.model import preset

    return preset(settings.actuator or "pendulum").replace(**(settings.plant or {}))


def loop_gains(args):
    """The PID's gains of a command that runs the loop; refused for the LQI, which has none."""
    if args.controller != "pid" and args.gains is not None:
        raise UsageError(f"--gains sets the PID's gains; the {args.controller.upper()} controller has none "
                         "(it is designed from the nominal model)")  # fmt: skip
    return parse_gains(args.gains or GAINS_TEXT)


def _add_controller_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--controller", choices=("pid", "lqi"), default="pid",
        help="geometric PID (with --gains) or LQI designed for the same model (default pid)",
    )  # fmt: skip


def _add_scenario_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--beta-deg", type=float, default=PAPER_BETA_DEG,
                   help=f"incline angle in degrees (default {PAPER_BETA_DEG:g})")  # fmt: skip
    p.add_argument(
        "--plant", default=None, metavar="NAME=VALUE,...",
        help="true-plant parameters in SI units: m_h=KG,I_h=KG*M^2,r=M,m_a=KG,I_a=KG*M^2,l=M,g=M/S^2 "
        "(default: the nominal model, masses and inertias x --plant-scale)",
    )  # fmt: skip
    p.add_argument(
        "--plant-scale", type=float, default=None,
        help=f"multiply the m_h, I_h, m_a, I_a not given with --plant (default {PAPER_PLANT_SCALE:g}, the "
        "paper's model error; 1 with --robot: a robot file is that robot)",
    )  # fmt: skip
    p.add_argument("--actuator", choices=ACTUATORS, default=None, help=f"(default {ACTUATORS[0]})")
    p.add_argument("--gains", default=None, help=f"kp,kd,ki of the PID (default {GAINS_TEXT})")
    _add_controller_option(p)
    p.add_argument(
        "--T", type=float, default=PAPER_T, help=f"horizon in seconds (default {PAPER_T:g}, the paper's)"
    )
    p.add_argument(
        "--dt", type=float, default=None,
        help=f"RK4 step in seconds (default {PAPER_DT:g}, or the largest below it that divides the control "
        "period)",
    )  # fmt: skip
    p.add_argument("--x64", action="store_true", help="compute in float64")
    _add_hardware_options(p)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="hoopjax", description=__doc__.splitlines()[0].replace("``", ""))
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("simulate", help="simulate one closed-loop scenario and save it as .npz")
    p.add_argument(
        "--scenario",
        choices=SCENARIOS,
        default=SCENARIOS[0],
        help="the reference: a set point, a ramp or a sinusoid (default fixed_point)",
    )
    _add_scenario_options(p)
    p.add_argument("--seed", type=int, default=0, help="seed of the sensor noise (default 0)")
    p.add_argument(
        "--omega-a-limit", type=float, default=100.0, metavar="RAD/S",
        help="freeze and flag the run when |omega_a| exceeds this (default 100; inf: never)",
    )  # fmt: skip
    p.add_argument(
        "--no-figure", action="store_true",
        help="write only the .npz (default: also its figure, the same name with .png)",
    )  # fmt: skip
    p.add_argument("--out", required=True, help="output .npz file (and its figure, .png beside it)")
    p.set_defaults(run=cmd_simulate)

    p = sub.add_parser(
        "plot", help="draw a run saved by simulate (position, error, velocity, actuator, torque)"
    )
    p.add_argument("run_file", metavar="RUN.npz", help="a file written by hoopjax simulate")
    p.add_argument("--out", required=True, help="output figure, .png or .pdf")
    p.set_defaults(run=cmd_plot)

    p = sub.add_parser("reproduce", help="the paper's three scenarios: figures and summary.json")
    _add_scenario_options(p)
    p.add_argument("--no-animation", action="store_true", help="skip the GIF of each scenario (10 s each)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--out", required=True, help="output directory (figures, GIFs, summary.json, config.json)")
    p.set_defaults(run=cmd_reproduce)

    p = sub.add_parser("animate", help="animate a run saved by simulate (GIF)")
    p.add_argument("run_file", metavar="RUN.npz", help="a file written by hoopjax simulate")
    p.add_argument("--out", required=True, help="output .gif file")
    p.add_argument("--fps", type=int, default=10, help="frames per second (default 10; long runs sped up)")
    p.set_defaults(run=cmd_animate)

    p = sub.add_parser("sweep", help="Monte-Carlo robustness sweep over the parameter/incline box")
    p.add_argument("--gains", default=None, help=f"kp,kd,ki of the PID (default {GAINS_TEXT})")
    p.add_argument("--n", type=int, default=4096, help="number of rollouts (default 4096)")
    p.add_argument("--seed", type=int, default=0, help="seed of the plant draws and sensor noise (default 0)")
    p.add_argument(
        "--spread",
        type=float,
        default=SWEEP_SPREAD,
        help=f"m_h, I_h, m_a, I_a x U[1-s, 1+s] (default {SWEEP_SPREAD:g})",
    )
    p.add_argument("--beta-deg", type=float, default=SWEEP_BETA_DEG,
                   help=f"beta ~ U[-B, B] degrees (default {SWEEP_BETA_DEG:g})")  # fmt: skip
    p.add_argument("--actuator", choices=ACTUATORS, default=None, help=f"(default {ACTUATORS[0]})")
    _add_controller_option(p)
    p.add_argument("--T", type=float, default=SWEEP_T, help=f"horizon in seconds (default {SWEEP_T:g})")
    p.add_argument(
        "--dt", type=float, default=None,
        help=f"RK4 step in seconds (default {SWEEP_DT:g}, or the largest below it that divides the control "
        "period)",
    )  # fmt: skip
    p.add_argument("--chunk", type=int, default=None, help="rollouts per chunk (default 8192 per device)")
    p.add_argument("--x64", action="store_true", help="compute in float64")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_device_options(p)
    _add_hardware_options(p)
    p.add_argument("--out", required=True, help="output directory (summary.json, results.npz)")
    p.set_defaults(run=cmd_sweep)

    p = sub.add_parser("bench", help="time the standard 10,000-rollout workload")
    p.add_argument("--n", type=int, default=10_000, help="rollouts (default 10000)")
    p.add_argument("--steps", type=int, default=4_000, help="RK4 steps per rollout (default 4000)")
    p.add_argument("--repeats", type=int, default=3, help="timed runs; the best is reported (default 3)")
    p.add_argument("--json", default=None, help="also write the result to this file (default: none)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--compare", action="store_true",
        help="time the ideal loop and the hardware flags' loop (default: the realistic preset) in one run",
    )  # fmt: skip
    _add_device_options(p)
    _add_hardware_options(p)
    p.set_defaults(run=cmd_bench, dt=None)

    p = sub.add_parser(
        "conditions",
        help="check gains against the paper's conditions (kICond), (kpCond); exit 0 if they hold, 1 if not",
    )
    p.add_argument("--gains", required=True, help="kp,kd,ki")
    p.add_argument("--actuator", choices=ACTUATORS, default=None, help=f"(default {ACTUATORS[0]})")
    p.add_argument(
        "--robot", default=None, metavar="FILE.toml",
        help="judge the gains on this robot's model (its [plant] and actuator; default: the paper's)",
    )  # fmt: skip
    p.add_argument("--delta", type=float, default=None, help="override delta (default 1 - I_min/I_max)")
    p.add_argument("--mu", type=float, default=None, help="override mu (default from the Corollary)")
    p.add_argument("--kappa", type=float, default=None, help="override kappa (default 1.5/mu)")
    p.add_argument("--r", type=float, default=None, help="override the r in k1, k2 (default hoop radius)")
    p.add_argument("--kx", type=float, default=100.0, help="actuator speed bound k_X in mu (default 100)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=cmd_conditions)

    _register_plugins(sub)
    for command in sub.choices.values():
        command.add_argument(
            "--no-compile-cache", action="store_true",
            help=f"compile afresh, without reading or writing the compilation cache (default: on, in "
            f"${CACHE_ENV} or {default_cache_dir()})",
        )  # fmt: skip
    return parser


#: The environment variable that moves the compilation cache.
CACHE_ENV = "HOOPJAX_CACHE_DIR"


def default_cache_dir() -> str:
    """Where compiled programs are kept between runs: $HOOPJAX_CACHE_DIR, else the user's cache
    folder ($XDG_CACHE_HOME or ~/.cache) under hoopjax/jax."""
    if os.environ.get(CACHE_ENV):
        return os.environ[CACHE_ENV]
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "hoopjax", "jax")


def enable_compile_cache(args) -> None:
    """JAX's persistent compilation cache, so that a command run again skips XLA's compile.

    Every program is kept, however quick its compile (the rollouts' are 1-30 s). A cache that
    cannot be used (an unwritable folder) only costs the compile: JAX then warns and goes on.
    """
    if getattr(args, "no_compile_cache", False):
        return
    import jax

    jax.config.update("jax_compilation_cache_dir", default_cache_dir())
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


class _Helpers:
    """What a plugin subcommand may use from this module."""

    UsageError = UsageError
    GAINS_TEXT = GAINS_TEXT
    parse_floats = staticmethod(parse_floats)
    parse_gains = staticmethod(parse_gains)
    add_device_options = staticmethod(lambda p: _add_device_options(p))
    output_dir = staticmethod(lambda text, flag="--out": output_dir(text, flag))
    add_hardware_options = staticmethod(lambda p: _add_hardware_options(p))
    resolve_hardware = staticmethod(lambda args, dt: resolve_hardware(args, dt))
    nominal = staticmethod(lambda settings: _nominal(settings))
    configure_devices = staticmethod(lambda args: configure_devices(args))
    atomic_write = staticmethod(lambda path, data: _atomic_write(path, data))


def _register_plugins(sub) -> None:
    """Subcommands from other packages (entry-point group ``hoopjax.commands``), e.g. ``tune``."""
    from importlib.metadata import entry_points

    for ep in entry_points(group="hoopjax.commands"):
        ep.load()(sub, _Helpers)


def _add_device_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("devices and processes")
    g.add_argument(
        "--cpu-devices",
        type=int,
        default=None,
        help=f"on CPU, split the host into this many JAX devices, at most {MAX_CPU_DEVICES} "
        "(default: one per core)",
    )
    g.add_argument(
        "--coordinator", default=None, metavar="HOST:PORT",
        help="address of process 0, for a multi-process run (default: one process)",
    )  # fmt: skip
    g.add_argument("--num-processes", type=int, default=1, help="processes in the run (default 1)")
    g.add_argument("--process-id", type=int, default=0, help="this process's rank, 0 to N-1 (default 0)")
    g.add_argument(
        "--peer-timeout", type=float, default=DEFAULT_PEER_TIMEOUT, metavar="S",
        help=f"how long to wait for the other processes to join, or for a lost one, s "
        f"(default {DEFAULT_PEER_TIMEOUT})",
    )  # fmt: skip


def configure_devices(args) -> None:
    """Before JAX starts: one CPU device per core (XLA otherwise runs one), and jax.distributed."""
    import os

    from hoopjax._devices import use_cpu_cores

    count = args.cpu_devices if args.cpu_devices is not None else (os.cpu_count() or 1)
    if not 1 <= count <= MAX_CPU_DEVICES:
        raise UsageError(f"--cpu-devices must be between 1 and {MAX_CPU_DEVICES}, got {count}")
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_force_host_platform_device_count" in flags and args.cpu_devices is not None:
        _warn(f"XLA_FLAGS sets the CPU device count ({flags.strip()!r}); --cpu-devices {count} is ignored")
    elif "xla_force_host_platform_device_count" not in flags:
        with warnings.catch_warnings():  # in-process callers (tests) may have started JAX already
            warnings.simplefilter("ignore")
            use_cpu_cores(count)
    if distributed_options(args):
        from hoopjax.sweeps import initialize_distributed

        initialize_distributed(
            args.coordinator, args.num_processes, args.process_id, timeout=args.peer_timeout
        )


#: Seconds a process of a multi-process run waits for the others to join, or for a lost one.
DEFAULT_PEER_TIMEOUT = 60
SUPERVISED = "HOOPJAX_SUPERVISED"


def distributed_options(args) -> bool:
    """Check the multi-process flags before anything starts; True when the run is multi-process."""
    if not hasattr(args, "coordinator"):
        return False
    if not 1 <= args.num_processes <= 65536:
        raise UsageError(f"--num-processes must be between 1 and 65536, got {args.num_processes}")
    if not 0 <= args.process_id < args.num_processes:
        raise UsageError(f"--process-id must be in [0, {args.num_processes}) for --num-processes "
                         f"{args.num_processes}, got {args.process_id}")  # fmt: skip
    if not (math.isfinite(args.peer_timeout) and 1 <= args.peer_timeout <= 3600):
        raise UsageError(f"--peer-timeout must be between 1 and 3600 s, got {args.peer_timeout:g}")
    if args.coordinator is None:
        if args.num_processes != 1:
            raise UsageError("--num-processes > 1 needs --coordinator host:port")
        return False
    host, sep, port = args.coordinator.rpartition(":")
    if not sep or not host.strip("[]") or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise UsageError(f"--coordinator must be host:port with a port in 1-65535, got {args.coordinator!r}")
    return True


#: Lines of a fatal error inside XLA's distributed runtime (glog), kept from the user's terminal.
_FATAL = re.compile(
    rb"^(F\d{4} \d\d:\d\d:\d\d|\*\*\* Check failure|E\d{4} [\d:. ]+ +\d+ coordination_service)"
)


def _supervise(argv: list[str], args) -> int:
    """Run a multi-process command in a child process and turn a lost or missing peer into one line.

    XLA's coordination service aborts the whole process (SIGABRT, a C++ stack trace) when a
    peer does not join within the timeout or stops sending heartbeats; only a parent can
    report that cleanly.
    """
    import os
    import subprocess

    env = dict(os.environ, **{SUPERVISED: "1"})
    child = subprocess.Popen([sys.executable, "-m", "hoopjax", *argv], env=env, stderr=subprocess.PIPE)
    fatal = []
    pending = b""
    try:
        while True:
            chunk = child.stderr.read1(65536) if hasattr(child.stderr, "read1") else child.stderr.read(1)
            if not chunk:
                break
            pending += chunk
            *lines, pending = re.split(rb"(?<=[\r\n])", pending)
            for line in lines:
                if fatal or _FATAL.match(line):
                    fatal.append(line)
                else:
                    sys.stderr.buffer.write(line)
            sys.stderr.flush()
        code = child.wait()
    except KeyboardInterrupt:
        child.wait()
        print(f"hoopjax {args.command}: interrupted", file=sys.stderr)
        return 130
    if pending and not fatal:
        sys.stderr.buffer.write(pending)
    text = b"".join(fatal).decode(errors="replace")
    if code == 0 or not (code < 0 or code == 134) or not text:
        if text:
            sys.stderr.write(text)
        return code
    timeout = f"{args.peer_timeout:g} s (--peer-timeout)"
    if "RegisterTask" in text or "Barrier" in text or "connect" in text.lower():
        reason = (f"not every one of the {args.num_processes} processes joined {args.coordinator} within "
                  f"{timeout}; start them all with the same --coordinator and --num-processes")  # fmt: skip
    else:
        reason = f"a process of the run stopped answering for {timeout}; the run was abandoned"
    print(f"hoopjax {args.command}: error: {reason}", file=sys.stderr)
    return 1


def plant_scale(args) -> float:
    """The scale of the true plant's masses and inertias: as given, else the paper's model error,
    or none for a robot file (which describes the robot as it is)."""
    if args.plant_scale is not None:
        return args.plant_scale
    return 1.0 if args.robot else PAPER_PLANT_SCALE


def _scenario_kwargs(args) -> dict:
    settings, hardware, dt = resolve_hardware(args, PAPER_DT)
    return dict(
        beta_deg=args.beta_deg,
        plant_overrides=parse_plant(args.plant),
        plant_scale=plant_scale(args),
        actuator=settings.actuator or "pendulum",
        nominal_overrides=settings.plant,
        gains=loop_gains(args),
        T=args.T,
        dt=dt,
        hardware=hardware,
        controller=args.controller,
    ), settings


#: (flag, attribute) of every file a command reads, and of every file or folder it writes.
INPUT_FLAGS = (("--robot", "robot"), ("--motor", "motor"), ("RUN.npz", "run_file"))
OUTPUT_FLAGS = (("--out", "out"), ("--json", "json"))


def refuse_outputs_that_are_inputs(args) -> None:
    """An output that names an input (``simulate --robot r.npz --out r.npz``) would destroy it:
    refused before any work."""
    inputs = {}
    for flag, attribute in INPUT_FLAGS:
        value = getattr(args, attribute, None)
        if isinstance(value, str) and value:
            inputs[os.path.realpath(value)] = flag
    for flag, attribute in OUTPUT_FLAGS:
        value = getattr(args, attribute, None)
        if not isinstance(value, str) or not value:
            continue
        real = os.path.realpath(value)
        if real in inputs:
            raise UsageError(
                f"{flag} {value!r} is also the input {inputs[real]}: writing it would destroy it"
            )


def _writable_dir(path: pathlib.Path) -> bool:
    """Whether files can be created in ``path`` (an existing directory)."""
    import os

    return os.access(path, os.W_OK | os.X_OK)


def output_file(text: str, flag: str = "--out", suffix: str | None = None) -> pathlib.Path:
    """The path of an output file, checked before any work: not empty, not a directory, and in
    a directory that exists or can be created (nothing is created here)."""
    if not text or not text.strip():
        raise UsageError(f"{flag} needs a file name, got {text!r}")
    path = pathlib.Path(text)
    if suffix is not None and path.suffix != suffix:
        raise UsageError(f"{flag} must name a {suffix} file, got {text!r}")
    if path.is_dir():
        raise UsageError(f"{flag} {text!r} is a directory, not a file")
    _ensure_dir(path.parent, flag, text)
    return path


def output_dir(text: str, flag: str = "--out") -> pathlib.Path:
    """The path of an output directory, checked before any work (nothing is created here)."""
    if not text or not text.strip():
        raise UsageError(f"{flag} needs a directory name, got {text!r}")
    path = pathlib.Path(text)
    if path.exists() and not path.is_dir():
        raise UsageError(f"{flag} must be a directory, got the file {text!r}")
    _ensure_dir(path, flag, text)
    return path


def _ensure_dir(path: pathlib.Path, flag: str, text: str) -> None:
    """The nearest existing ancestor of ``path`` (itself included) is a writable directory."""
    for parent in (path, *path.parents):
        if parent.exists():
            if not parent.is_dir():
                raise UsageError(f"{flag} {text!r}: {str(parent)!r} is a file, not a directory")
            if not _writable_dir(parent):
                raise UsageError(f"{flag} {text!r}: cannot write in {str(parent)!r}")
            return


def _dtype(args):
    if args.x64:
        import jax

        jax.config.update("jax_enable_x64", True)
        return "float64"
    return None


def cmd_simulate(args) -> int:
    import numpy as np

    from hoopjax.plants.hoop.scenarios import paper_scenario, to_npz_dict
    from hoopjax.simulation import STATUS_NAMES

    out = output_file(args.out, "--out", suffix=".npz")
    dtype = _dtype(args)
    kwargs, settings = _scenario_kwargs(args)
    scenario = paper_scenario(args.scenario, **kwargs)
    if not 0 <= args.seed < 2**63:
        raise UsageError(f"--seed must be in [0, 2^63), got {args.seed}")
    if math.isnan(args.omega_a_limit) or args.omega_a_limit <= 0:
        raise UsageError(f"--omega-a-limit must be positive, got {args.omega_a_limit:g}")
    trajectory = scenario.run(dtype=dtype, seed=args.seed, omega_a_limit=args.omega_a_limit)
    from hoopjax import __version__, robot
    from hoopjax._io import atomic_savez

    config = {"command": "simulate", "scenario": args.scenario, **scenario.describe(), "seed": args.seed,
              "omega_a_limit": args.omega_a_limit,
              "hardware": robot.describe(settings, scenario.hardware, scenario.dt),
              "dtype": "float64" if args.x64 else "float32", "hoopjax_version": __version__}  # fmt: skip
    import json

    metrics = {f"metric_{k}": np.asarray(v) for k, v in trajectory.metrics.arrays().items()}
    arrays = to_npz_dict(trajectory)
    atomic_savez(out, **arrays, **metrics, config=np.asarray(json.dumps(config)))
    figure = None
    if not args.no_figure:
        from hoopjax.plants.hoop import plots

        figure = out.with_suffix(".png")
        plots.save(arrays, config, plots.metrics_of(metrics), figure)
    m = trajectory.metrics
    status = int(m.status)
    settling = float(m.settling_time)
    if status:
        settled = f"none (the run failed at t = {float(m.failure_time):.4g} s; ISE up to then)"
    else:
        settled = f"{settling:.4g} s" if math.isfinite(settling) else "never (within the run)"
    print(
        f"ISE {float(m.ise):.4g} m^2 s, settling time {settled}"
        + f", peak position {float(m.peak_position):.4g} m at {float(m.peak_time):.4g} s, "
        f"max |tau| {float(m.max_abs_tau):.4g} N m, max |omega_a| {float(m.max_abs_omega_a):.4g} rad/s, "
        f"status: {STATUS_NAMES[status]}"
    )
    if status:
        when = float(m.failure_time)
        _warn(f"rollout stopped at t = {when:g} s ({STATUS_NAMES[status]}); states after it are frozen")
    print(f"wrote {out} ({trajectory.t.shape[0]} samples)" + (f" and {figure}" if figure else ""))
    return 0


def cmd_plot(args) -> int:
    out = output_file(args.out, "--out")
    if out.suffix not in (".png", ".pdf"):
        raise UsageError(f"--out must name a .png or .pdf file, got {args.out!r}")
    from hoopjax.plants.hoop import plots
    from hoopjax.plants.hoop.animation import load_run

    arrays, config = load_run(args.run_file)
    plots.save(arrays, config, plots.metrics_of(arrays), out)
    print(f"wrote {out}")
    return 0


def cmd_animate(args) -> int:
    out = output_file(args.out, "--out", suffix=".gif")
    if not 1 <= args.fps <= 60:
        raise UsageError(f"--fps must be between 1 and 60, got {args.fps}")
    from hoopjax.plants.hoop.animation import load_run, save_gif

    arrays, config = load_run(args.run_file)
    frames = save_gif(arrays, config, out, fps=args.fps)
    print(f"wrote {out} ({frames} frames at {args.fps} per second)")
    return 0


def cmd_reproduce(args) -> int:

    from hoopjax import __version__, robot
    from hoopjax._io import ResultFiles
    from hoopjax.plants.hoop.reproduce import reproduce
    from hoopjax.plants.hoop.scenarios import SCENARIOS, paper_scenario

    ResultFiles.ensure_free(output_dir(args.out), "reproduce")
    dtype = _dtype(args)
    kwargs, settings = _scenario_kwargs(args)
    scenarios = {name: paper_scenario(name, **kwargs) for name in SCENARIOS}
    first = next(iter(scenarios.values()))
    config = {
        "command": "reproduce",
        "scenarios": {name: sc.describe() for name, sc in scenarios.items()},
        "hardware": robot.describe(settings, first.hardware, first.dt),
        "dtype": "float64" if args.x64 else "float32",
        "hoopjax_version": __version__,
    }
    summary = reproduce(args.out, scenarios=scenarios, dtype=dtype, config=config,
                        animate=not args.no_animation, progress=not args.no_progress)  # fmt: skip
    for name in SCENARIOS:
        row = summary[name]
        settle = row["settling_time_2pct"]
        print(f"{name:16s} ISE {row['ise']:.4g} m^2 s, RMS error {row['rms_error']:.4g} m, settling time "
              + (f"{settle:.4g} s" if settle is not None else "never")
              + f", max |tau| {row['max_abs_tau']:.4g} N m, status: {row['status_message']}")  # fmt: skip
    print(f"wrote figures (PNG, PDF), {'animations, ' if not args.no_animation else ''}summary.json "
          f"and config.json to {args.out}")  # fmt: skip
    return 0


def cmd_sweep(args) -> int:
    import json

    configure_devices(args)
    import jax

    from hoopjax._io import ResultFiles, rounded
    from hoopjax.sweeps import Criteria, box, sweep

    if not 1 <= args.n < 2**31:
        raise UsageError(f"--n must be a positive integer below 2^31, got {args.n}")
    if args.chunk is not None and not 1 <= args.chunk < 2**31:
        raise UsageError(f"--chunk must be a positive integer below 2^31, got {args.chunk}")
    if not 0 <= args.seed < 2**63:
        raise UsageError(f"--seed must be non-negative and below 2^63, got {args.seed}")
    out = output_dir(args.out)
    ResultFiles.ensure_free(out, "sweep")
    window = Criteria().tail_window
    if math.isfinite(args.T) and 0 < args.T < 4 * window:
        _warn(f"--T {args.T:g} s is short: success needs |o_e| <= {Criteria().tolerance:g} m over the final "
              f"{window:g} s, and the paper's loop settles in about 23 s")  # fmt: skip
    settings, hardware, dt = resolve_hardware(args, SWEEP_DT)
    dtype = _dtype(args)
    nominal = _nominal(settings)
    distribution = box(args.spread, args.beta_deg, nominal=nominal)
    k = loop_gains(args)
    controller = None
    if args.controller == "lqi":
        from hoopjax.control import lqi

        controller = lqi(nominal)
    result = sweep(
        distribution,
        n=args.n,
        seed=args.seed,
        gains=k,
        controller=controller,
        T=args.T,
        dt=dt,
        chunk=args.chunk,
        dtype=dtype,
        progress=not args.no_progress,
        hardware=hardware,
    )
    if jax.process_index() != 0:
        return 0
    from hoopjax import __version__, robot

    summary = dict(result.summary)
    summary.update(
        controller=args.controller,
        gains={"kp": k.kp, "kd": k.kd, "ki": k.ki} if args.controller == "pid" else None,
        spread=args.spread,
        beta_deg=args.beta_deg,
        nominal=nominal.as_dict(),
        actuator_preset=nominal.actuator,
        hardware=robot.describe(settings, hardware, dt),
        hoopjax_version=__version__,
    )
    summary = rounded(summary)
    with ResultFiles(out, "sweep") as files:  # committed together: a kill leaves the old pair or the new one
        files.write_bytes("summary.json", (json.dumps(summary, indent=2) + "\n").encode())
        files.savez("results.npz", **result.metrics, **result.samples)
    n = summary["n"]
    se = lambda p: math.sqrt(max(p * (1 - p), 0.0) / n)  # noqa: E731  binomial standard error
    success, diverged, lost = summary["success_rate"], summary["diverged_rate"], summary["lost_track_rate"]
    print(f"{n} rollouts: success {success:.3f} ± {se(success):.3f}, "
          f"diverged {diverged:.3f} ± {se(diverged):.3f}, lost track {lost:.3f} ± {se(lost):.3f}, "
          f"mean capped ISE {summary['mean_capped_ise']:.4g} m^2 s, "
          f"median ISE {summary['median_ise']} m^2 s, p95 peak torque {summary['max_abs_tau_p95']} "
          f"N m ({summary['wall_time_s']:.3g} s)")  # fmt: skip
    print(f"success: {summary['success_definition']}")
    print(f"wrote {out / 'summary.json'} and {out / 'results.npz'}")
    return 0


def cmd_bench(args) -> int:
    import json

    if args.json is not None:
        output_file(args.json, "--json")
    configure_devices(args)
    from hoopjax.bench import BENCH_DT, REALISTIC, run_benchmark, run_comparison

    settings = hardware_settings(args)
    if args.compare and settings == type(settings)():
        settings = REALISTIC
    from hoopjax import robot
    from hoopjax.simulation import step_for_rate

    # The standard 0.01 s step, or the largest below it that divides the control period.
    dt = BENCH_DT if settings.control_rate is None else step_for_rate(settings.control_rate, BENCH_DT)
    hardware = robot.resolve(settings, dt)
    for name in ("n", "steps", "repeats"):
        if not 1 <= getattr(args, name) < 2**31:
            raise UsageError(f"--{name} must be a positive integer below 2^31, got {getattr(args, name)}")
    from tqdm.auto import tqdm

    phases = (args.repeats + 2) * (2 if args.compare else 1)
    with tqdm(total=phases, desc="bench", disable=args.no_progress, leave=False, unit="phase") as bar:

        def progress(message):
            bar.set_postfix_str(message)
            if message.startswith("compiling"):
                bar.write(f"bench: {message}", file=sys.stderr)
            bar.update(1)

        options = dict(n=args.n, steps=args.steps, repeats=args.repeats, dt=dt, progress=progress)
        if args.compare:
            result = run_comparison(hardware, **options)
        else:
            result = run_benchmark(hardware=hardware, **options)
    result["hardware"] = robot.describe(settings, hardware, dt)
    text = json.dumps(result, indent=2)
    print(text)
    if args.json:
        _atomic_write(pathlib.Path(args.json), (text + "\n").encode())
    return 0


def cmd_conditions(args) -> int:
    import json

    from hoopjax import robot
    from hoopjax.conditions import bounds, default_constants

    gains = parse_gains(args.gains)
    settings = robot.load_robot(args.robot) if args.robot else robot.RobotSettings()
    if args.actuator is not None:
        settings = settings.merged(robot.RobotSettings(actuator=args.actuator))
    nominal = _nominal(settings)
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
        "model": {**nominal.as_dict(), "actuator": nominal.actuator, "robot_file": settings.robot_file},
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
        _warn(
            f"kappa = {kappa:g} is outside the Corollary's interval (1/mu, 2/mu) = ({1 / mu:g}, {2 / mu:g})"
        )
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


def _atomic_write(path: pathlib.Path, data: bytes) -> None:
    from hoopjax._io import atomic_write_bytes

    atomic_write_bytes(path, data)


def _warn(message: str) -> None:
    print(f"hoopjax: warning: {message}", file=sys.stderr)


def main(argv=None) -> int:
    parser = build_parser()
    command = "hoopjax"
    try:
        args, unknown = parser.parse_known_args(argv)
        command = f"hoopjax {args.command}"
        if unknown:  # named by its subcommand, whose options they are not
            raise UsageError(f"unrecognized arguments: {' '.join(unknown)}", prog=command)
        refuse_outputs_that_are_inputs(args)
        enable_compile_cache(args)
        if distributed_options(args) and os.environ.get(SUPERVISED) != "1":
            return _supervise(list(sys.argv[1:] if argv is None else argv), args)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            with contextlib.suppress(BrokenPipeError):
                code = args.run(args)
        for message in dict.fromkeys(str(w.message).splitlines()[0] for w in caught):
            _warn(message)
        return code
    except (UsageError, ValueError) as exc:
        command = getattr(exc, "prog", None) or command
        print(f"{command}: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{command}: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:  # a full disk, an I/O error: the previous result is kept, as the commit promises
        where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
        print(
            f"{command}: error: {exc.strerror or exc}{where} (no file is left half-written)", file=sys.stderr
        )
        return 1


if __name__ == "__main__":
    sys.exit(main())
