"""The ``hoopjax`` entry point: parse, check outputs against inputs, run, and report.

Bad input ends with one line on stderr and exit status 2; warnings are one line each;
Ctrl-C ends with one line and exit status 130; an I/O error (a full disk) with one line and
exit status 1, the previous result kept.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
import warnings

from hoopjax.cli._cache import add_cache_option, enable_compile_cache
from hoopjax.cli._devices import SUPERVISED, distributed_options, supervise
from hoopjax.cli._errors import EXIT_INTERRUPTED, EXIT_USAGE, Parser, UsageError, warn
from hoopjax.cli._outputs import refuse_outputs_that_are_inputs
from hoopjax.cli._problem import chosen_model
from hoopjax.cli._registry import register_commands

DESCRIPTION = "The hoopjax command line: thin wrappers around the library."


def build_parser(argv=None) -> argparse.ArgumentParser:
    """The parser of the command line ``argv`` (default ``sys.argv[1:]``): its flags and defaults
    are those of the plant it names (``--model``, or its robot file's ``model``)."""
    parser = Parser(prog="hoopjax", description=DESCRIPTION)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    register_commands(sub, chosen_model(sys.argv[1:] if argv is None else argv))
    for command in sub.choices.values():
        add_cache_option(command)
    return parser


def main(argv=None, *, runner=None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``) and return its exit status.

    ``runner(run, args)`` calls the command's ``run(args)`` (default: directly, in this thread);
    the console script runs it in a thread beside the main one (:func:`console_main`).
    """
    parser = build_parser(argv)
    command = "hoopjax"
    try:
        args, unknown = parser.parse_known_args(argv)
        command = f"hoopjax {args.command}"
        args.argv = list(sys.argv[1:] if argv is None else argv)  # the command line, for the records
        if unknown:  # named by its subcommand, whose options they are not
            raise UsageError(f"unrecognized arguments: {' '.join(unknown)}", prog=command)
        refuse_outputs_that_are_inputs(args)
        enable_compile_cache(args)
        if distributed_options(args) and os.environ.get(SUPERVISED) != "1":
            return supervise(args.argv, args)
        code = 0
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                code = args.run(args) if runner is None else runner(args.run, args)
            except BrokenPipeError:  # `hoopjax ... | head`: the reader left; so does the output
                with contextlib.suppress(OSError, ValueError):
                    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        for message in dict.fromkeys(str(w.message).splitlines()[0] for w in caught):
            warn(message)
        return code
    except (UsageError, ValueError) as exc:
        command = getattr(exc, "prog", None) or command
        print(f"{command}: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:  # a full disk, an I/O error: the previous result is kept, as the commit promises
        where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
        print(
            f"{command}: error: {exc.strerror or exc}{where} (no file is left half-written)", file=sys.stderr
        )
        return 1


def beside_the_main_thread(run, args) -> int:
    """``run(args)`` in a thread of its own while this (the main) thread waits, free to act on a
    signal: Python runs a signal's handler in the main thread only, between its own steps, and
    a thread inside one XLA call (a sweep's chunk: measured 64 s) takes none. What ``run``
    returns or raises, this returns or raises."""
    outcome = {}

    def work():
        try:
            outcome["code"] = run(args)
        except BaseException as exc:  # handed to the main thread, which reports it
            outcome["error"] = exc

    worker = threading.Thread(target=work, name=f"hoopjax {args.command}", daemon=True)
    worker.start()
    while worker.is_alive():
        worker.join(0.1)
    if "error" in outcome:
        raise outcome["error"]
    return outcome["code"]


def console_main() -> None:
    """The ``hoopjax`` console script: :func:`main` in a process of its own.

    Ctrl-C ends the process at once with one line and exit status 130, as a kill would (every
    result is committed atomically, and a commit in progress finishes first): raising
    KeyboardInterrupt instead can be swallowed inside JAX's callbacks, and a teardown under a
    running XLA computation can crash. The command runs beside the main thread, which acts on
    Ctrl-C within 0.1 s (:func:`beside_the_main_thread`). Once the work is done, a late Ctrl-C
    is ignored.
    """
    from hoopjax._io import commits_finished

    prog = f"hoopjax {sys.argv[1]}" if len(sys.argv) > 1 and not sys.argv[1].startswith("-") else "hoopjax"

    def interrupted(signum, frame):
        with commits_finished():  # the command's commit in progress, if any, first
            # Raw writes: the handler may have interrupted a buffered write, whose buffer would
            # raise "reentrant call" rather than write.
            if os.environ.get(SUPERVISED) != "1":  # the supervising parent reports it
                with contextlib.suppress(Exception):
                    os.write(2, f"{prog}: interrupted\n".encode())
            os._exit(EXIT_INTERRUPTED)

    signal.signal(signal.SIGINT, interrupted)
    code = main(runner=beside_the_main_thread)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    sys.exit(code)
