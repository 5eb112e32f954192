"""Robot logs: reading and checking them, and replaying their commands open loop."""

import json
import pathlib

import numpy as np
import pytest
from conftest import QUICK_EMITTER

from hoopjax.cli import main
from hoopjax.logs import check_columns, read_log, write_log

ROOT = pathlib.Path(__file__).resolve().parent.parent
EXAMPLE_LOG = ROOT / "hoopjax" / "robots" / "gearmotor_hoop_log.csv"
CHANNELS = ("o", "omega", "theta_a", "omega_a")


def test_replaying_the_commands_of_a_sampled_run_reproduces_it(tmp_path, capsys):
    """The commands a 100 Hz loop applied, logged at its control instants and replayed open loop
    from the same state, drive the plant through the same states (float64, bit for bit here)."""
    closed = tmp_path / "closed.npz"
    common = ["--dt", "0.005", "--x64", "--no-figure"]
    assert main(["simulate", "--T", "2", "--control-rate", "100", *common, "--out", str(closed)]) == 0
    run = np.load(closed)
    rows = np.arange(0, run["t"].shape[0] - 1, 2)  # the control instants (2 steps a period)
    log = tmp_path / "log.csv"
    write_log(log, run["t"][rows], {"tau": run["command"][rows], "o": run["o"][rows]}, comment="test")
    x0 = ",".join(f"{k}={float(run[k][0])!r}" for k in ("o", "omega", "theta_a", "omega_a", "o_int"))
    replay = tmp_path / "replay.npz"
    assert main(["simulate", "--commands", str(log), "--x0", x0, *common, "--out", str(replay)]) == 0
    again = np.load(replay)
    n = again["t"].shape[0]
    assert n == rows[-1] + 1  # the log's span: its last row ends the run
    shorter = tmp_path / "shorter.npz"
    assert main(["simulate", "--commands", str(log), "--T", "1", *common, "--out", str(shorter)]) == 0
    assert np.load(shorter)["t"][-1] == 1.0  # --T takes the first seconds of the log
    for name in ("o", "omega", "theta_a", "omega_a", "command", "tau"):
        np.testing.assert_allclose(again[name], run[name][:n], rtol=0, atol=1e-12, err_msg=name)
    config = json.loads(str(again["config"]))
    assert config["controller"] == "replay" and config["commands"] == str(log) and config["gains"] is None


def test_a_replay_holds_each_command_to_the_next_row():
    import jax.numpy as jnp

    from hoopjax.core import CommandReplay

    replay = CommandReplay(times=jnp.array([0.1, 0.2, 0.5]), commands=jnp.array([1.0, 2.0, 3.0]))
    at = lambda t: float(replay.evaluate(jnp.asarray(t), None, None)[0])  # noqa: E731
    assert [at(t) for t in (0.0, 0.1, 0.15, 0.2 - 1e-9, 0.2, 0.49, 0.5, 7.0)] == [0, 1, 1, 1, 2, 2, 3, 3]
    # A row within half a step after the time counts from it (the accumulated time's rounding).
    early = CommandReplay(times=replay.times, commands=replay.commands, half_step=0.005)
    assert float(early.evaluate(jnp.asarray(0.2 - 1e-7), None, None)[0]) == 2.0
    assert float(replay.evaluate(jnp.asarray(0.3), None, None)[1]) == 1.0  # its state is the time


def test_a_dithered_controller_adds_its_held_dither_to_the_command():
    """On a zero controller (a replay of zeros) the command at each control instant is that
    instant's dither row; with a zero dither the paper's loop runs as without it, to the bit (to
    1e-14 under the suite's quick loop emitter, conftest.py, whose fused loops round by how
    the program fuses: measured 9e-16)."""
    import dataclasses

    import hoopjax
    from hoopjax.core import CommandReplay, Dithered, Hardware, TorqueSource, sampled
    from hoopjax.plants.hoop.scenarios import paper_scenario

    rate, dt, T = 100.0, 0.005, 1.0
    hardware = Hardware(actuator=TorqueSource(), timing=sampled(rate, dt))
    scenario = paper_scenario("fixed_point", plant_scale=1.0, T=T, dt=dt, hardware=hardware)
    times = np.arange(0.0, T, 1 / rate)
    dither = np.where(np.arange(times.size) // 5 % 2 == 0, 0.5, -0.5)

    def run(controller):
        system = dataclasses.replace(scenario.system, controller=controller)
        return hoopjax.simulate(system, x0=scenario.x0, T=T, dt=dt, dtype="float64")

    zero = CommandReplay(times, np.zeros_like(times), 0.5 / rate)
    alone = run(Dithered(zero, CommandReplay(times, dither, 0.5 / rate)))
    instants = np.arange(0, alone.t.shape[0] - 1, 2)
    np.testing.assert_array_equal(np.asarray(alone.command)[instants], dither)
    pid = scenario.system.controller
    plain, dithered = run(pid), run(Dithered(pid, zero))
    tolerance = {"rtol": 1e-14, "atol": 1e-14} if QUICK_EMITTER else {"rtol": 0, "atol": 0}
    for name in ("o", "omega", "theta_a", "omega_a"):
        np.testing.assert_allclose(
            getattr(dithered.states, name), getattr(plain.states, name), err_msg=name, **tolerance
        )


def test_the_example_log_is_a_valid_log_of_the_example_robot():
    log = read_log(EXAMPLE_LOG)
    assert check_columns(log, CHANNELS, ("tau",)) == ("tau",) and set(log.columns) == {"tau", *CHANNELS}
    assert len(log) == 2000 and np.allclose(np.diff(log.t), 0.005)
    counts = log.columns["o"] / (-0.18) / (2 * np.pi / 4096)  # theta = -o / r in whole counts
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)


@pytest.mark.parametrize(
    "text,message",
    [
        ("t,tau\n0,1\n0,2\n", "t must be strictly increasing (row 2: 0 after 0)"),
        ("t,o\n0,1\n1,2\n", "needs the command column tau; tau missing"),
        ("t,voltage\n0,1\n1,2\n", "a voltage column needs a voltage-driven motor model"),
        ("t,tau,speed\n0,1,2\n1,2,3\n", "unknown column 'speed'; known: t, tau, o, omega"),
        ("t,tau\n0,1\n1,nan\n", "column 'tau' is not finite at row 2"),
        ("t,tau\n0,1\n1\n", "row 2: 1 values for 2 columns"),
        ("t,tau\n0,1\n1,x\n", "row 2: not all numbers"),
        ("t,tau\n0,1\n", "needs at least 2 rows, got 1"),
        ("tau\n1\n2\n", "has no time column 't'"),
        ("t,tau,tau\n0,1,1\n1,2,2\n", "a column is named twice"),
    ],
)
def test_a_bad_log_is_one_line_and_exit_2(tmp_path, capsys, text, message):
    log = tmp_path / "log.csv"
    log.write_text(text)
    out = tmp_path / "run.npz"
    assert main(["simulate", "--commands", str(log), "--no-figure", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not out.exists()


def test_x0_sets_the_initial_state_of_a_closed_loop_run(tmp_path):
    out = tmp_path / "run.npz"
    assert main(["simulate", "--x0", "o=-1,omega_a=0.5", "--T", "0.05", "--dt", "0.01", "--no-figure",
                 "--out", str(out)]) == 0  # fmt: skip
    run = np.load(out)
    assert (run["o"][0], run["omega"][0], run["omega_a"][0]) == (-1.0, np.float32(-0.1), 0.5)


def test_replay_flags_that_cannot_apply_are_refused(tmp_path, capsys):
    log = tmp_path / "log.npz"
    np.savez(log, t=np.array([0.0, 1.0]), tau=np.array([0.0, 1.0]))
    for argv, message in (
        (["--gains", "1,2,3"], "takes no --gains or --controller"),
        (["--controller", "lqi"], "takes no --gains or --controller"),
        (["--x0", "speed=1"], "--x0: unknown parameter 'speed'"),
        (["--out", str(log)], "is also the input --commands"),
        (["--T", "1.5"], "--T 1.5 s is longer than the log, which covers 1 s"),
    ):
        out = ["--out", str(tmp_path / "r.npz")] if "--out" not in argv else []
        assert main(["simulate", "--commands", str(log), *argv, *out]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err
    assert main(["simulate", "--commands", str(tmp_path / "none.csv"), "--out", str(tmp_path / "r.npz")]) == 2
    assert "is not a file" in capsys.readouterr().err
    assert log.exists() and not (tmp_path / "r.npz").exists()
