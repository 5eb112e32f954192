"""Tests run with x64 available; accuracy and gradient tests ask for float64 explicitly."""

import atexit
import os
import shutil
import tempfile

import jax
import pytest

# The command line keeps compiled programs between runs; tests keep theirs out of the user's cache
# (unless HOOPJAX_CACHE_DIR names one). One folder for the session (made before the workers start,
# so they share it, and removed by the process that made it) and for every test, not only the
# command line's: a program compiled by one test is loaded by the next.
if "HOOPJAX_CACHE_DIR" not in os.environ:
    os.environ["HOOPJAX_CACHE_DIR"] = tempfile.mkdtemp(prefix="hoopjax-test-cache-")
    atexit.register(shutil.rmtree, os.environ["HOOPJAX_CACHE_DIR"], ignore_errors=True)
CACHE_DIR = os.environ["HOOPJAX_CACHE_DIR"]

# Tests compile with JAX's "disable most optimizations" (LLVM's lowest level: the same XLA
# programs, HLO passes and fusions unchanged; the suite's compiling fell from 565 s to 410 s, and
# each operation may round otherwise than the optimized code). Set by environment, so the
# command lines the tests start compile the same way (their bit-for-bit comparisons with this
# process hold); the goldens' commands compile as a user's (tests/test_goldens.py), and tests
# marked ``optimized`` (those that run more than they compile) with LLVM's optimizations (their
# loop emitter stays the suite's, below: XLA reads its flags once). HOOPJAX_TEST_OPTIMIZED=1
# compiles everything as a user's.
QUICK_COMPILE_ENV = "JAX_DISABLE_MOST_OPTIMIZATIONS"
OPTIMIZED = os.environ.get("HOOPJAX_TEST_OPTIMIZED") == "1"
if OPTIMIZED:
    os.environ.pop(QUICK_COMPILE_ENV, None)
else:
    os.environ[QUICK_COMPILE_ENV] = "1"
jax.config.update("jax_disable_most_optimizations", not OPTIMIZED)

# And with XLA's older CPU loop emitter (LLVM IR) in place of its MLIR "fusion emitters", whose
# MLIR pipeline per fusion was most of the compiling: the suite's CPU time fell from 871 s to
# 586 s, its wall time from 470 s to 323 s (one machine, one hour). Its loops round otherwise and
# by how a program fuses: a sweep with sensors on two devices no longer matched one bit for bit,
# nor a loop with a zero dither the loop without. So the goldens' commands compile as a user's
# (``as_a_user``), the two-device sweeps with hardware run both commands with XLA's own emitter
# (``with_xla_s_emitter``), and two comparisons hold to rounding under it (QUICK_EMITTER). XLA
# dies on a flag it does not know: a JAX that lacks this one is asked first, once, in a fresh
# interpreter, and the suite then goes without.
QUICK_XLA_FLAG = "--xla_cpu_use_fusion_emitters=false"
QUICK_XLA_FLAG_CHECKED = "HOOPJAX_TEST_XLA_FLAG_CHECKED"


def with_xla_flags(env: dict, add: str = "", drop: str = "") -> dict:
    """``env`` with the flag ``add`` in its XLA_FLAGS and every flag naming ``drop`` out of it
    (XLA_FLAGS left out where none remain): the one place the suite edits XLA's flags."""
    flags = [f for f in env.get("XLA_FLAGS", "").split() if not (drop and drop in f)] + add.split()
    out = {k: v for k, v in env.items() if k != "XLA_FLAGS"}
    return {**out, "XLA_FLAGS": " ".join(flags)} if flags else out


def _xla_knows(flag: str) -> bool:
    import subprocess
    import sys

    probe = "import jax.numpy as jnp; jnp.zeros(1).block_until_ready()"
    env = with_xla_flags(dict(os.environ), add=flag)
    try:
        run = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, timeout=120)
    except subprocess.TimeoutExpired:
        return False
    return run.returncode == 0


if not OPTIMIZED and QUICK_XLA_FLAG_CHECKED not in os.environ:  # the first process; its workers inherit
    os.environ[QUICK_XLA_FLAG_CHECKED] = "1"
    if _xla_knows(QUICK_XLA_FLAG):
        os.environ["XLA_FLAGS"] = with_xla_flags(dict(os.environ), add=QUICK_XLA_FLAG)["XLA_FLAGS"]
#: Whether this process emits its loops so (a few comparisons hold to rounding only then).
QUICK_EMITTER = QUICK_XLA_FLAG in os.environ.get("XLA_FLAGS", "").split()


def with_xla_s_emitter(env: dict) -> dict:
    """``env`` without the quick emitter: a command started with it emits its loops as a user's."""
    return with_xla_flags(env, drop=QUICK_XLA_FLAG)


def as_a_user(env: dict) -> dict:
    """``env`` without the suite's quick compile: a command started with it compiles as a user's."""
    return {k: v for k, v in with_xla_s_emitter(env).items() if k != QUICK_COMPILE_ENV}


def without_a_device_count(env: dict) -> dict:
    """``env`` with no CPU device count in XLA_FLAGS (the suite's quick compile kept)."""
    return with_xla_flags(env, drop="xla_force_host_platform_device_count")


jax.config.update("jax_enable_x64", True)
jax.config.update("jax_compilation_cache_dir", CACHE_DIR)
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)

import hoopjax as hj  # noqa: E402

#: Test files, slowest first (measured; the rest follow in their own order). Two workers take
#: files in this order, one file each at a time (``--dist loadfile``), so the longest go first and
#: the two finish together instead of one waiting on the other's last heavy file.
SLOWEST_FIRST = (
    "test_conformance.py", "test_identify.py", "test_goldens.py", "test_tuning.py", "test_cli.py",
    "test_sweeps.py", "test_gradients.py", "test_sphere.py", "test_cli_sphere.py", "test_rare_failures.py",
    "test_realism.py", "test_api.py", "test_tuning_sphere.py", "test_export.py", "test_control.py",
    "test_integration.py", "test_logs.py", "test_dynamics.py",
)  # fmt: skip


def pytest_collection_modifyitems(items):
    rank = {name: i for i, name in enumerate(SLOWEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: tests keep their order


F64 = "float64"


def pytest_configure(config):
    config.addinivalue_line("markers", "optimized: compile this test's programs with LLVM's optimizations")


@pytest.fixture(autouse=True)
def _compile_as_marked(request, monkeypatch):
    if OPTIMIZED or request.node.get_closest_marker("optimized") is None:
        yield
        return
    # The flag is in no key of JAX's in-memory caches: programs compiled before are dropped, and
    # those compiled here after (the sweep engine's cache and the persistent one key on it).
    monkeypatch.delenv(QUICK_COMPILE_ENV)  # and the command lines it starts
    try:
        jax.config.update("jax_disable_most_optimizations", False)
        jax.clear_caches()
        yield
    finally:
        jax.config.update("jax_disable_most_optimizations", True)
        jax.clear_caches()


@pytest.fixture
def nominal():
    return hj.pendulum()


def central_differences(f, x, relative_step=1e-5):
    """d f / d x_i by central differences with steps relative_step * x_i (f scalar, x a 1-D array)."""
    import jax.numpy as jnp

    out = []
    for i in range(x.shape[0]):
        h = relative_step * float(x[i])
        e = jnp.zeros_like(x).at[i].set(h)
        out.append((float(f(x + e)) - float(f(x - e))) / (2 * h))
    return out


def commands_at_once(*argvs, env: dict, timeout: float = 600) -> list:
    """``hoopjax ARGV`` for each of ``argvs``, started together in fresh interpreters (each then
    compiles while the others do); their completed processes, in order."""
    import subprocess
    import sys

    pipes = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE, "text": True}
    procs = [subprocess.Popen([sys.executable, "-m", "hoopjax", *argv], env=env, **pipes) for argv in argvs]
    done = []
    try:
        for argv, proc in zip(argvs, procs, strict=True):
            out, err = proc.communicate(timeout=timeout)
            done.append(subprocess.CompletedProcess(argv, proc.returncode, out, err))
    finally:
        for proc in procs:  # none outlives a timeout
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    return done


def assert_flags_mean(argv, settings, dt: float) -> None:
    """The command line ``argv``'s hardware flags resolve to the Hardware that the library makes
    of ``settings`` (a ``robot.RobotSettings``) at step ``dt``: the same tree, the same leaves."""
    import numpy as np

    from hoopjax import robot
    from hoopjax.cli._hardware import hardware_settings
    from hoopjax.cli._main import build_parser

    argv = [*argv, "--out", "unused"]  # parsed, not run
    args, _ = build_parser(argv).parse_known_args(argv)
    flags, library = robot.resolve(hardware_settings(args), dt), robot.resolve(settings, dt)
    assert jax.tree_util.tree_structure(flags) == jax.tree_util.tree_structure(library)
    for a, b in zip(jax.tree_util.tree_leaves(flags), jax.tree_util.tree_leaves(library), strict=True):
        np.testing.assert_array_equal(a, b)
