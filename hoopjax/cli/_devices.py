"""The devices argument group: CPU device count and multi-process runs (jax.distributed),
with a supervising parent that turns a lost peer into one line."""

from __future__ import annotations

import argparse
import math
import re
import sys
import warnings

from hoopjax._devices import MAX_CPU_DEVICES
from hoopjax.cli._errors import EXIT_INTERRUPTED, UsageError, warn

#: Seconds a process of a multi-process run waits for the others to join, or for a lost one.
DEFAULT_PEER_TIMEOUT = 60
SUPERVISED = "HOOPJAX_SUPERVISED"


def add_device_options(p: argparse.ArgumentParser) -> None:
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
        warn(f"XLA_FLAGS sets the CPU device count ({flags.strip()!r}); --cpu-devices {count} is ignored")
    elif "xla_force_host_platform_device_count" not in flags:
        with warnings.catch_warnings():  # in-process callers (tests) may have started JAX already
            warnings.simplefilter("ignore")
            use_cpu_cores(count)
    if distributed_options(args):
        from hoopjax.sweeps import initialize_distributed

        initialize_distributed(
            args.coordinator, args.num_processes, args.process_id, timeout=args.peer_timeout
        )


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


def supervise(argv: list[str], args) -> int:
    """Run a multi-process command in a child process and turn a lost or missing peer into one line.

    XLA's coordination service aborts the whole process (SIGABRT, a C++ stack trace) when a
    peer does not join within the timeout or stops sending heartbeats; only a parent can
    report that cleanly.
    """
    import os
    import signal
    import subprocess

    # This parent waits for its child on Ctrl-C (the child ends itself, its commit first),
    # instead of the console script's immediate exit.
    signal.signal(signal.SIGINT, signal.default_int_handler)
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
        child.send_signal(signal.SIGINT)  # a terminal's Ctrl-C reached it too; a kill of the parent did not
        child.wait()
        print(f"hoopjax {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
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
