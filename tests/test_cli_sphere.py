"""The sphere through the command line (``--model sphere``): what each command writes, and a
one-line refusal with exit status 2, nothing written, for each bad input."""

import json
import math

import numpy as np
import pytest
from conftest import assert_flags_mean, commands_at_once, with_xla_s_emitter

from hoopjax.cli import main

SPHERE = ["--model", "sphere"]
QUICK = ["--T", "1", "--dt", "0.01"]


def test_simulate_writes_the_sphere_s_run_and_plot_and_animate_redraw_it(tmp_path, capsys):
    out = tmp_path / "run.npz"
    assert main(["simulate", *SPHERE, *QUICK, "--out", str(out)]) == 0
    data = np.load(out)
    n = 101
    for key in ("t", "x", "y", "x_ref", "y_ref"):
        assert data[key].shape == (n,), key
    assert data["q_s"].shape == data["q_a"].shape == (n, 4)
    assert data["omega_s"].shape == data["omega_a"].shape == data["tau"].shape == (n, 3)
    np.testing.assert_allclose(np.linalg.norm(data["q_a"], axis=-1), 1.0, atol=1e-6)  # kept on the sphere
    config = json.loads(str(data["config"]))
    assert config["model"] == "sphere" and config["scenario"] == "go_to_point"
    assert (config["beta_deg"], config["psi_deg"]) == pytest.approx((10.0, 30.0))
    assert (data["x"][0], data["y"][0], data["x_ref"][0]) == (-3.0, 0.0, 0.0)
    assert "status: ok" in capsys.readouterr().out
    assert (tmp_path / "run.png").stat().st_size > 20_000
    assert main(["plot", str(out), "--out", str(tmp_path / "again.pdf")]) == 0
    assert main(["animate", str(out), "--out", str(tmp_path / "run.gif"), "--fps", "5"]) == 0
    assert "wrote" in capsys.readouterr().out and (tmp_path / "run.gif").stat().st_size > 10_000


def test_the_sphere_runs_on_three_geared_dc_motors_within_their_current_limit(tmp_path, capsys):
    """The example motor, inductive (L/R = 1 ms: a current state per motor), on each of the three
    axes, 200 Hz control: each motor's current stays within its driver's 10 A, and the joint torque
    within what that current gives. (The conformance suite runs the quasi-static motor.)"""
    out = tmp_path / "motor.npz"
    (tmp_path / "motor.toml").write_text("[motor]\ncurrent_limit = 10.0\ninductance = 0.000299\n")
    argv = ["simulate", *SPHERE, "--T", "0.5", "--dt", "0.0025", "--control-rate", "200",
            "--motor", str(tmp_path / "motor.toml"), "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    data = np.load(out)
    assert data["current"].shape == data["tau"].shape == (201, 3)
    assert np.max(np.abs(data["current"])) <= 10.0 * (1 + 1e-6) and np.max(np.abs(data["current"])) > 9.0
    assert np.max(np.abs(data["tau"])) <= 13.0 + 1e-6  # 43 x 0.0302 N m/A x 10 A at standstill
    assert json.loads(str(data["config"]))["hardware"]["actuator"]["type"] == "dc_motor"
    assert "status: ok" in capsys.readouterr().out and (tmp_path / "motor.png").stat().st_size > 20_000


def test_a_replay_of_three_torque_columns_holds_each_row_from_rest(tmp_path):
    log = tmp_path / "commands.csv"
    log.write_text("t,tau_1,tau_2,tau_3\n0,0.5,0,0\n0.5,0,-0.5,0.1\n1,0,0,0\n")
    out = tmp_path / "replay.npz"
    assert main(["simulate", *SPHERE, "--commands", str(log), "--beta-deg", "0", "--dt", "0.01",
                 "--no-figure", "--out", str(out)]) == 0  # fmt: skip
    data = np.load(out)
    t, tau = data["t"], data["tau"]
    assert t[-1] == pytest.approx(1.0)  # the log's span
    np.testing.assert_allclose(tau[t < 0.495], [[0.5, 0, 0]] * int(np.sum(t < 0.495)), atol=1e-7)
    np.testing.assert_allclose(tau[(t > 0.505) & (t < 0.995)][0], [0, -0.5, 0.1], atol=1e-7)
    assert (data["x"][0], data["y"][0]) == (0.0, 0.0) and np.all(data["q_s"][0] == [1, 0, 0, 0])
    assert np.all(data["omega_s"][0] == 0) and np.abs(data["x"][-1]) > 1e-4  # the torque rolled it


def test_conditions_of_the_sphere_are_its_own(capsys):
    assert main(["conditions", *SPHERE, "--gains", "16,7,4", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["model"]["name"] == "sphere" and result["satisfied"]
    assert result["constants"]["mu"] == pytest.approx(29.5638, abs=1e-3)  # docs/sphere.md
    assert result["ki_max"] == pytest.approx(9.447, abs=1e-3)
    assert main(["conditions", *SPHERE, "--gains", "16,7,12"]) == 1  # k_I above the sphere's bound


def test_bench_times_the_sphere_beside_the_hoop(capsys):
    assert main(["bench", *SPHERE, "--n", "4", "--steps", "5", "--repeats", "1", "--no-progress"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["sphere"]["model"] == "sphere" and result["hoop"]["model"] == "hoop"
    assert result["sphere_over_hoop"] == pytest.approx(
        result["sphere"]["rollout_steps_per_s"] / result["hoop"]["rollout_steps_per_s"]
    )


def _log(tmp_path, text):
    path = tmp_path / "commands.csv"
    path.write_text(text)
    return str(path)


BAD = [
    (["--actuator", "cart"], "invalid choice: 'cart' (choose from 'pendulum')"),
    (["--plant", "m_s=-1"], "m_s must be positive"),
    (["--plant", "J_1=1"], "violate the triangle inequality"),
    (["--plant", "m_h=1"], "unknown parameter 'm_h'"),
    (["--x0", "q_a_0=0.9"], "x0.q_a must be a unit quaternion"),
    (["--x0", "q_a_7=1"], "unknown parameter 'q_a_7'"),
    (["--psi-deg", "nan"], "psi_deg must be finite"),
    (["--noise", "o=0.1"], "--noise: unknown parameter 'o'; known: p, attitude, omega_s, omega_a"),
    (["--control-rate", "100", "--velocity", "estimated"], "give it measured velocities (gyros)"),
    (["--commands", "t,tau\n0,1\n1,2\n"], "needs the command columns tau_1, tau_2, tau_3"),
    (["--commands", "t,tau_1,tau_2,tau_3\n0,0,0,0\nnan,1,1,1\n"], "column 't' is not finite at row 2"),
    (["--commands", "t,tau_1,tau_2,tau_3\n0,0,0,0\n1,1,1,1\n0.5,0,0,0\n"], "t must be strictly increasing"),
]


@pytest.mark.parametrize("extra,message", BAD, ids=[" ".join(b[0])[:40] for b in BAD])
def test_bad_input_to_the_sphere_is_one_line_exit_2(tmp_path, capsys, extra, message):
    extra = list(extra)
    if extra[0] == "--commands":
        extra[1] = _log(tmp_path, extra[1])
    out = tmp_path / "x.npz"
    code = main(["simulate", *SPHERE, "--T", "0.05", "--dt", "0.01", *extra, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith("hoopjax simulate: error:"), err
    assert message in err, err
    assert not out.exists() and not (tmp_path / "x.png").exists()


@pytest.mark.parametrize(
    "argv,message",
    [
        (["export", *SPHERE, "--control-rate", "100"], "the sphere has no export module"),
        (["identify", "log.csv", *SPHERE], "the sphere has no identification module"),
        (["excite", *SPHERE, "--torque-limit", "5"], "the sphere has no identification module"),
        (["bench", *SPHERE, "--control-rate", "50", "--noise", "p=0.001"], "give no --noise"),
        (["simulate", "--model"], "argument --model: expected one argument"),
    ],
)
def test_commands_the_sphere_does_not_take_refuse_it_in_one_line(tmp_path, capsys, argv, message):
    (tmp_path / "log.csv").write_text("t,tau_1,tau_2,tau_3\n0,0,0,0\n1,0,0,0\n")
    argv = [str(tmp_path / a) if a == "log.csv" else a for a in argv]
    out = {"bench": ["--json", str(tmp_path / "out")], "excite": ["--out", str(tmp_path / "out.csv")]}.get(
        argv[0], ["--out", str(tmp_path / "out")]
    )
    assert main([*argv, *out]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "out.csv").exists()
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_a_sphere_sweep_is_the_same_on_two_devices_as_on_one(tmp_path):
    """Bit for bit, with the hardware the sphere takes (a torque limit, 50 Hz sampled control with a
    period of delay, sensor noise on every channel, encoders, friction): 10 rollouts on one device
    and on two, both emitting XLA's loops as a user's do (conftest.py). The flags mean what the
    library's settings do."""
    import os

    from hoopjax import robot

    flags = ["--torque-limit", "30", "--control-rate", "50", "--delay", "1",
             "--friction", "viscous=0.01,coulomb=0.02,rolling=0.005", "--encoder-counts", "4096",
             "--noise", "p=0.001,attitude=0.002,omega_s=0.01,omega_a=0.02"]  # fmt: skip
    settings = robot.RobotSettings(
        model="sphere", torque_limit=30.0, control_rate=50.0, delay=1, encoder_counts=4096,
        friction={"viscous": 0.01, "coulomb": 0.02, "rolling": 0.005},
        noise={"p": 0.001, "attitude": 0.002, "omega_s": 0.01, "omega_a": 0.02},
    )  # fmt: skip
    argv = ["sweep", *SPHERE, "--n", "10", "--seed", "2", *QUICK, "--no-progress", *flags]
    assert_flags_mean(argv, settings, 0.01)
    argvs = ([*argv, "--cpu-devices", str(d), "--out", str(tmp_path / f"on{d}")] for d in (1, 2))
    for run in commands_at_once(*argvs, env=with_xla_s_emitter(dict(os.environ))):
        assert run.returncode == 0, run.stderr
    assert json.loads((tmp_path / "on2" / "summary.json").read_text())["devices"] == 2
    here, data = np.load(tmp_path / "on1" / "results.npz"), np.load(tmp_path / "on2" / "results.npz")
    assert set(here.files) == set(data.files) and {"ise", "psi", "m_s"} <= set(here.files)
    for key in here.files:
        np.testing.assert_array_equal(data[key], here[key], err_msg=key)
    # The box: each rollout's own draw, the slope in [0, 10] deg rising along any direction.
    assert np.all((data["psi"] >= 0) & (data["psi"] < 2 * math.pi)) and np.ptp(data["psi"]) > 2.0
    assert np.all((data["beta"] >= 0) & (data["beta"] <= math.radians(10.0) + 1e-6))
    assert len(set(data["m_s"].tolist())) == 10 and np.all(data["r"] == data["r"][0])


def test_the_sphere_s_jax_free_defaults_agree_with_what_they_name():
    """defaults.py is read without JAX; what it names is defined in the folder too: the parameters,
    and every initial-state name sets its own component."""
    import dataclasses

    from hoopjax.plants.sphere import SphereParams, defaults, scenarios

    assert tuple(defaults.PARAMETER_UNITS) == tuple(f.name for f in dataclasses.fields(SphereParams))
    assert set(defaults.SCALED_FIELDS) < set(defaults.PARAMETER_UNITS)
    assert scenarios.SCENARIOS == defaults.SCENARIOS
    rest = scenarios.at_rest()
    flat = lambda x: np.concatenate([np.ravel(v) for v in x])  # noqa: E731
    for i, name in enumerate(defaults.INITIAL_STATE):  # the names in the state's own order
        changed = flat(scenarios.with_initial(rest, {name: 7.0})) != flat(rest)
        assert np.flatnonzero(changed).tolist() == [i], name


def test_a_robot_file_naming_the_sphere_makes_every_flag_the_sphere_s(tmp_path, capsys):
    """Without --model, the robot file's model picks the flags (the parser's first pass) and the
    robot: its [plant] is the controller's model and, without --plant-scale, the true plant."""
    robot = tmp_path / "sphere.toml"
    robot.write_text('model = "sphere"\ntorque_limit = 30.0\n[plant]\nm_a = 3.0\n')
    out = tmp_path / "run.npz"
    argv = [
        "simulate",
        "--robot",
        str(robot),
        "--psi-deg",
        "60",
        "--T",
        "0.05",
        "--dt",
        "0.01",
        "--no-figure",
    ]
    assert main([*argv, "--out", str(out)]) == 0
    config = json.loads(str(np.load(out)["config"]))
    assert config["model"] == "sphere" and config["psi_deg"] == pytest.approx(60.0)
    assert config["plant"]["m_a"] == config["nominal"]["m_a"] == 3.0
    assert config["hardware"]["actuator"]["torque_limit"] == 30.0


def test_reproduce_writes_the_sphere_s_three_scenarios(tmp_path, capsys):
    out = tmp_path / "r"
    argv = ["reproduce", *SPHERE, "--T", "0.5", "--dt", "0.01", "--no-animation", "--no-progress"]
    assert main([*argv, "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) == {"go_to_point", "straight_line", "circle", "units", "config"}
    assert summary["config"]["model"] == "sphere"
    for name in ("go_to_point", "straight_line", "circle"):
        assert summary[name]["status_message"] == "ok" and summary[name]["ise"] > 0
        assert (out / f"{name}.png").stat().st_size > 20_000 and (out / f"{name}.pdf").exists()
    assert summary["go_to_point"]["settling_band"] == pytest.approx(0.06)  # 2 % of its 3 m
    assert "go_to_point" in capsys.readouterr().out
