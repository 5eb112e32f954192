"""Monte-Carlo sweeps: sampling, outcomes, and invariance to chunking, devices and processes."""

import dataclasses
import json
import os
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import assert_flags_mean, commands_at_once, with_xla_s_emitter

import hoopjax as hj
from hoopjax.cli import main
from hoopjax.plants.hoop import HoopDistribution
from hoopjax.sweeps import Box, Criteria, Grid, box, sweep

SMALL = dict(T=1.0, dt=0.01, progress=False)


@pytest.fixture(scope="module")
def reference_sweep():
    return sweep(n=37, seed=3, **SMALL)


def assert_same(a, b):
    for group in ("metrics", "samples"):
        x, y = getattr(a, group), getattr(b, group)
        assert set(x) == set(y)
        for key in x:
            np.testing.assert_array_equal(x[key], y[key], err_msg=f"{group}.{key}")


def test_box_samples_lie_in_their_ranges(reference_sweep):
    s, nominal = reference_sweep.samples, hj.pendulum()
    for name in ("m_h", "I_h", "m_a", "I_a"):
        ratio = s[name] / getattr(nominal, name)
        assert ratio.min() >= 0.5 - 1e-6 and ratio.max() <= 1.5 + 1e-6 and ratio.std() > 0.15
    for name in ("r", "l", "g"):
        np.testing.assert_allclose(s[name], getattr(nominal, name), rtol=1e-7)
    assert np.abs(s["beta"]).max() <= np.radians(20) + 1e-7 and s["beta"].std() > 0.1
    np.testing.assert_allclose(s["x0_o"], -2.0)
    assert len(set(s["m_h"].tolist())) == 37  # independent draws


def test_results_do_not_depend_on_chunking(reference_sweep):
    one_chunk = sweep(n=150, seed=3, **SMALL)
    three_chunks = sweep(n=150, seed=3, chunk=64, **SMALL)
    assert (one_chunk.summary["chunk"], three_chunks.summary["chunk"]) == (192, 64)  # 1 vs 3 chunks
    assert_same(one_chunk, three_chunks)
    for key, value in reference_sweep.metrics.items():  # and a rollout's result is its own, whatever n
        np.testing.assert_array_equal(one_chunk.metrics[key][:37], value, err_msg=key)
    other = sweep(n=37, seed=4, **SMALL)
    assert not np.array_equal(other.samples["m_h"], reference_sweep.samples["m_h"])
    with pytest.warns(UserWarning, match=r"chunk 7 runs as 1 chunk\(s\) of 64 rollouts: chunks are"):
        rounded = sweep(n=37, seed=3, chunk=7, **SMALL)  # the same program: no compile
    assert rounded.summary["chunk"] == 64


def test_outcomes_follow_their_definitions():
    """Nominal plant at 20 deg succeeds; beyond the 36.6 deg limit the actuator runs away and is frozen."""
    grid = Grid(factors={"m_h": (1.0,)}, beta=(np.radians(20.0), np.radians(60.0)))
    result = sweep(grid, T=40.0, dt=0.01, progress=False)
    m = result.metrics
    assert result.summary["n"] == 2
    assert list(m["success"]) == [True, False] and list(m["diverged"]) == [False, True]
    assert m["max_abs_omega_a"][1] <= 100.0 and np.isfinite(m["failure_time"][1])
    assert m["capped_ise"][1] == 20.0 and m["capped_ise"][0] == pytest.approx(min(m["ise"][0], 20.0))
    assert m["tail_max_abs_error"][0] <= 0.01
    assert result.summary["success_rate"] == 0.5 and result.summary["diverged_rate"] == 0.5
    strict = sweep(grid, T=40.0, dt=0.01, progress=False, criteria=Criteria(tolerance=1e-9))
    assert not strict.metrics["success"][0]
    # A bound on the tracking error below the initial 3 m: both rollouts lose track at t = 0,
    # are counted as such (not as diverged) and cost the cap.
    tight = sweep(grid, T=40.0, dt=0.01, progress=False, criteria=Criteria(error_limit=1.0))
    assert list(tight.metrics["lost_track"]) == [True, True] and not tight.metrics["diverged"].any()
    assert list(tight.metrics["failure_time"]) == [0.0, 0.0] and (tight.metrics["capped_ise"] == 20.0).all()
    assert tight.summary["lost_track_rate"] == 1.0 and tight.summary["success_rate"] == 0.0
    assert tight.summary["taken_over"]["median_settling_time"] == "the successful rollouts"
    assert tight.summary["status_codes"]["3"].startswith("lost track")


def test_the_failure_margin_is_positive_exactly_where_a_rollout_fails():
    """On a batch with every outcome: sign(margin) is the status (not ok: diverged or lost track);
    with the final window counted, it is the sweep's success; a frozen rollout's margin is
    1 - t_f / (T + dt), in (0, 1]."""
    from hoopjax.core import Metrics
    from hoopjax.sweeps import failure_margin

    T, dt = 8.0, 0.01
    result = sweep(box(), n=256, seed=1, T=T, dt=dt, progress=False)
    m = result.metrics
    failed = m["status"] != 0
    assert 10 < failed.sum() < 246 and (~m["success"] & ~failed).any()  # every kind of outcome
    np.testing.assert_array_equal(m["margin"] > 0, failed)
    assert np.all(m["margin"][failed] <= 1.0)
    np.testing.assert_allclose(m["margin"][failed], 1 - m["failure_time"][failed] / (T + dt), rtol=1e-6)
    metrics = Metrics(**{name: m[name] for name in Metrics._fields if name in m})
    settled = np.asarray(failure_margin(metrics, Criteria(), T, dt, settling=True))
    np.testing.assert_array_equal(settled > 0, ~m["success"])
    # The margin of a run that ends exactly at the speed bound is 0 (not failed); just past it
    # and frozen at the end, dt / (T + dt).
    edge = metrics._replace(status=np.array([0, 2]), max_abs_omega_a=np.array([100.0, 100.0]),
                            failure_time=np.array([np.inf, T]), tail_max_abs_error=np.zeros(2),
                            ise=np.ones(2), max_excursion=np.zeros(2))  # fmt: skip
    np.testing.assert_allclose(failure_margin(edge, Criteria(), T, dt), [0.0, dt / (T + dt)], rtol=1e-6)


def test_grid_covers_the_product():
    grid = Grid(
        factors={"m_a": (0.8, 1.2), "I_h": (0.5, 1.0, 1.5)}, beta=(-0.1, 0.1), x0_values={"o": (-1.0, 0.0)}
    )
    assert grid.size == 24
    result = sweep(grid, T=0.05, dt=0.01, progress=False)
    s = result.samples
    combos = {
        (round(a, 5), round(i, 6), round(b, 5), o)
        for a, i, b, o in zip(s["m_a"], s["I_h"], s["beta"], s["x0_o"], strict=True)
    }
    assert len(combos) == 24
    with pytest.raises(ValueError, match="grid of 24"):
        sweep(grid, n=10, **SMALL)


class _DuckBox:
    nominal = hj.pendulum()
    size = None

    def draw(self, key, index, dtype):
        return box().draw(key, index, dtype)


@dataclasses.dataclass(frozen=True)
class _UnregisteredBox(HoopDistribution):
    """A distribution of no registered model: its sweep has no default horizon or step."""

    model = ""
    nominal: object = hj.pendulum()
    x0: object = hj.PAPER_INITIAL_STATE

    def draw(self, key, index, dtype):
        return box().draw(key, index, dtype)


@pytest.mark.parametrize(
    "call,message",
    [
        (lambda: sweep(n=0, **SMALL), "n must be a positive integer"),
        (lambda: sweep(_UnregisteredBox(), n=4, progress=False), "T and dt have no default .* give both"),
        # a duck-typed object with draw, nominal and size: the interface is a base class
        (lambda: sweep(_DuckBox(), n=4, **SMALL), "must subclass hoopjax.sweeps.AbstractDistribution"),
        (lambda: sweep(n=4, chunk=0, **SMALL), "chunk must be a positive integer"),
        (lambda: sweep(n=4, devices=[], **SMALL), "devices must name at least one JAX device"),
        (lambda: sweep(n=4, seed=-1, **SMALL), "seed"),
        (lambda: sweep(n=4, T=-1.0, dt=0.01, progress=False), "T must be positive"),
        (lambda: box(spread=1.2), "spread"),
        (lambda: box(beta_deg=95.0), "beta range"),
        (lambda: Box(factors={"mass": (1, 2)}), "unknown plant parameter"),
        (lambda: Box(factors={"m_h": (2, 1)}), "low <= high"),
        (lambda: Box(x0_ranges={"speed": (0, 1)}), "unknown state component"),
        (lambda: sweep(n=4, gains=hj.Gains(kp=-1.0), **SMALL), "kp must be positive"),
        (lambda: sweep("box", n=4, **SMALL), "Box, a Grid"),
    ],
)
def test_bad_sweep_arguments(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def _run(args, env_extra=None, **kw):
    env = dict(os.environ, **(env_extra or {}))
    return subprocess.run(
        [sys.executable, "-m", "hoopjax", *args], capture_output=True, text=True, env=env, **kw
    )


SWEEP_ARGS = ["sweep", "--n", "37", "--seed", "3", "--T", "1", "--dt", "0.01", "--no-progress"]


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_two_processes_with_jax_distributed_equal_one(tmp_path, reference_sweep):
    port = _free_port()
    common = [*SWEEP_ARGS, "--cpu-devices", "1", "--coordinator", f"127.0.0.1:{port}", "--num-processes", "2"]
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "hoopjax",
                *common,
                "--process-id",
                str(i),
                "--out",
                str(tmp_path / f"p{i}"),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(2)
    ]
    for p in procs:
        _, err = p.communicate(timeout=240)
        assert p.returncode == 0, err
    summary = json.loads((tmp_path / "p0" / "summary.json").read_text())
    assert summary["processes"] == 2 and summary["devices"] == 2
    assert not (tmp_path / "p1").exists()  # only process 0 writes
    data = np.load(tmp_path / "p0" / "results.npz")
    for key, value in {**reference_sweep.metrics, **reference_sweep.samples}.items():
        np.testing.assert_array_equal(data[key], value, err_msg=key)


def test_sweep_cli_outputs(tmp_path, capsys):
    assert (
        main(["sweep", "--n", "8", "--T", "0.5", "--dt", "0.01", "--no-progress", "--out", str(tmp_path)])
        == 0
    )
    summary = json.loads((tmp_path / "summary.json").read_text())
    for key in ("n", "devices", "success_rate", "diverged_rate", "median_ise", "mean_capped_ise"):
        assert key in summary
    assert summary["n"] == 8
    data = np.load(tmp_path / "results.npz")
    for key in ("success", "diverged", "ise", "m_h", "I_h", "m_a", "I_a", "r", "l", "beta"):
        assert data[key].shape == (8,), key
    assert 0.0 <= summary["mean_capped_ise"] <= 20.0
    assert summary["units"]["mean_capped_ise"] == "m^2 s" and "final 5 s" in summary["success_definition"]
    assert summary["T"] == 0.5 and all(len(repr(v)) < 12 for v in summary.values() if isinstance(v, float))
    # A second sweep into the same folder replaces both files as one result.
    assert (
        main(["sweep", "--n", "5", "--T", "0.5", "--dt", "0.01", "--no-progress", "--out", str(tmp_path)])
        == 0
    )
    assert json.loads((tmp_path / "summary.json").read_text())["n"] == 5
    assert np.load(tmp_path / "results.npz")["ise"].shape == (5,)
    assert (tmp_path / "summary.json").is_symlink() and "success 0.000 ±" in capsys.readouterr().out


def test_a_peer_that_never_joins_is_one_line_within_the_timeout(tmp_path):
    start = time.perf_counter()
    args = ["--coordinator", f"127.0.0.1:{_free_port()}", "--num-processes", "2", "--peer-timeout", "1"]
    proc = _run([*SWEEP_ARGS, *args, "--cpu-devices", "1", "--out", str(tmp_path / "o")], timeout=120)
    assert proc.returncode == 1 and time.perf_counter() - start < 60
    assert proc.stderr.count("\n") == 1 and "did not" not in proc.stderr, proc.stderr
    assert "not every one of the 2 processes joined" in proc.stderr and "within 1 s" in proc.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "extra,message",
    [
        (["--n", "0"], "--n must be a positive integer"),
        (["--chunk", "0"], "--chunk must be a positive integer"),
        (["--seed", "-2"], "--seed must be a whole number in [0, 2^63)"),
        (["--seed", str(2**63)], "[0, 2^63)"),
        (["--n", str(2**31)], "below 2^31"),
        (["--spread", "1.5"], "spread"),
        (["--beta-deg", "95"], "beta range"),
        (["--dt", "0"], "dt must be positive"),
        (["--T", "-3"], "T must be positive"),
        (["--gains", "1,2"], "3 comma-separated"),
        (["--n", "many"], "a positive integer below 2^31, got 'many'"),
        (["--num-processes", "2"], "needs --coordinator"),
        (["--coordinator", "localhost:0"], "port in 1-65535"),
        (["--coordinator", "localhost:70000"], "port in 1-65535"),
        (["--coordinator", "localhost"], "host:port"),
        (
            ["--coordinator", "h:1", "--num-processes", "2", "--process-id", "2"],
            "--process-id must be in [0, 2)",
        ),
        (["--coordinator", "h:1", "--num-processes", "0"], "--num-processes must be between"),
        (["--coordinator", "h:1", "--num-processes", "2", "--peer-timeout", "0"], "--peer-timeout must be"),
        (["--cpu-devices", "100000"], "--cpu-devices must be between 1 and 256"),
        (["--cpu-devices", "0"], "--cpu-devices must be between 1 and 256"),
        (["--n", "2000000000"], "rollouts' results needs about"),
    ],
)
def test_sweep_cli_bad_options(tmp_path, capsys, extra, message):
    code = main(["sweep", "--no-progress", *extra, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and message in err, err


REALISM_FLAGS = (
    "--torque-limit 8 --control-rate 50 --delay 1 --noise o=0.001,theta_a=0.002 --encoder-counts 4096"
)


def test_a_sweep_with_hardware_is_the_same_on_two_devices_as_on_one(tmp_path):
    """Bit for bit, with every hardware feature in the loop (torque limit, sampled control, delay,
    noise, encoders, estimated velocities, friction), and shards of other sizes: 130 rollouts run as
    one shard of 192 on one device and two of 128 on two (the SPMD program XLA compiles for
    several devices rounds the sensors' arithmetic differently; each device runs the one-device
    program). At dt = 5 ms (the one SPMD program for both devices: 1 of the 130 rollouts differed).
    Both commands emit XLA's loops as a user's do (the suite's quick emitter, conftest.py, rounds
    a loop by its length). The ideal loop on two processes:
    test_two_processes_with_jax_distributed_equal_one. The flags mean what the library's settings
    do."""
    from hoopjax import robot

    settings = robot.RobotSettings(
        torque_limit=8.0,
        control_rate=50.0,
        delay=1,
        noise={"o": 0.001, "theta_a": 0.002},
        encoder_counts=4096.0,
        velocity="estimated",
        velocity_filter=0.02,
        friction={"viscous": 0.01, "coulomb": 0.05, "rolling": 0.005},
    )
    flags = [
        *REALISM_FLAGS.split(),
        "--velocity",
        "estimated",
        "--velocity-filter",
        "0.02",
        "--friction",
        "viscous=0.01,coulomb=0.05,rolling=0.005",
    ]
    args = ["sweep", "--n", "130", "--seed", "3", "--T", "2", "--dt", "0.005", "--no-progress", *flags]
    assert_flags_mean(args, settings, 0.005)
    argvs = ([*args, "--cpu-devices", str(d), "--out", str(tmp_path / f"on{d}")] for d in (1, 2))
    runs = commands_at_once(*argvs, env=with_xla_s_emitter(dict(os.environ)))
    for run in runs:
        assert run.returncode == 0, run.stderr
    one, two = (tmp_path / "on1", tmp_path / "on2")
    assert [json.loads((d / "summary.json").read_text())["chunk"] for d in (one, two)] == [192, 256]
    assert json.loads((two / "summary.json").read_text())["devices"] == 2
    here, there = np.load(one / "results.npz"), np.load(two / "results.npz")
    assert set(here.files) == set(there.files) and {"ise", "max_abs_tau", "beta"} <= set(here.files)
    for key in here.files:
        np.testing.assert_array_equal(there[key], here[key], err_msg=key)
    peaks = here["max_abs_tau"]
    assert peaks.max() <= 8.0 + 1e-6 and np.mean(peaks > 8.0 - 1e-3) > 0.5  # the limit binds


def test_a_sweep_non_finite_from_the_first_step_is_refused(tmp_path, capsys):
    out = tmp_path / "s"
    assert (
        main(["sweep", "--n", "8", "--T", "0.5", "--gains", "1e300,7,4", "--no-progress", "--out", str(out)])
        == 2
    )
    assert "not finite from its first step" in capsys.readouterr().err
    assert not out.exists()
