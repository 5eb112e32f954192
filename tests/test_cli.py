"""The command line: outputs, and one-line errors with exit status 2 for every bad input."""

import dataclasses
import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from hoopjax.cli import main

NPZ_KEYS = {
    "t",
    "o",
    "omega",
    "theta_a",
    "omega_a",
    "o_int",
    "o_ref",
    "tau",
    "tau_u",
    "command",
    "current",
}
SUMMARY_KEYS = {
    "ise",
    "settling_band",
    "settling_time_2pct",
    "final_abs_error",
    "rms_error",
    "max_abs_omega_a",
    "max_abs_tau",
}


def test_simulate_writes_npz(tmp_path, capsys):
    out = tmp_path / "run.npz"
    assert (
        main(["simulate", "--scenario", "sinusoidal", "--T", "0.5", "--dt", "0.01", "--out", str(out)]) == 0
    )
    data = np.load(out)
    assert {f for f in data.files if not f.startswith("metric_")} == NPZ_KEYS | {"config"}
    config = json.loads(str(data["config"]))  # the resolved configuration, to rerun from the file
    assert config["scenario"] == "sinusoidal" and config["dt"] == 0.01 and config["gains"]["kp"] == 16.0
    assert (
        config["plant"]["m_a"] == pytest.approx(3.28 * 1.5) and config["hardware"]["control_rate_hz"] is None
    )
    for key in NPZ_KEYS:
        assert data[key].shape == (51,), key
    assert data["t"][0] == 0.0 and data["t"][-1] == pytest.approx(0.5)
    assert data["o"][0] == pytest.approx(-2.0) and data["omega_a"][0] == pytest.approx(0.1)
    np.testing.assert_allclose(data["o_ref"], np.sin(0.2 * data["t"]), atol=1e-6)
    assert data["o"].dtype == np.float32
    out_text = capsys.readouterr().out
    assert "wrote" in out_text and "ISE" in out_text and "status: ok" in out_text
    assert float(data["metric_ise"]) > 0 and int(data["metric_status"]) == 0
    assert (tmp_path / "run.png").stat().st_size > 20_000  # its figure, beside it


def test_plot_redraws_a_run_with_every_limit_labelled(tmp_path, capsys):
    """A DC-motor run: the figure has the current panel and both torque limits in its legend."""
    from hoopjax.plants.hoop import plots
    from hoopjax.plants.hoop.animation import load_run

    run = tmp_path / "motor.npz"
    robot = pathlib.Path(__file__).resolve().parent.parent / "hoopjax" / "robots" / "gearmotor_hoop.toml"
    argv = ["simulate", "--T", "0.3", "--dt", "0.0025", "--robot", str(robot), "--torque-limit", "12",
            "--no-figure", "--out", str(run)]  # fmt: skip
    assert main(argv) == 0 and not (tmp_path / "motor.png").exists()
    assert main(["plot", str(run), "--out", str(tmp_path / "motor.pdf")]) == 0
    assert (tmp_path / "motor.pdf").stat().st_size > 10_000
    arrays, config = load_run(run)
    fig = plots.draw(arrays, config, plots.metrics_of(arrays))
    labels = [t.get_text() for a in fig.axes if a.get_legend() for t in a.get_legend().get_texts()]
    assert any(t.startswith("torque limit (command) ±12") for t in labels)
    assert any(t.startswith("motor current limit") for t in labels)
    assert any(t.startswith("current limit ±") for t in labels)  # the current panel
    assert "DC gear motor" in fig._suptitle.get_text() and "(16, 7, 4)" in fig._suptitle.get_text()
    assert main(["plot", str(run), "--out", str(tmp_path / "x.gif")]) == 2


def test_simulate_x64_and_overrides(tmp_path):
    out = tmp_path / "run.npz"
    argv = [
        "simulate",
        "--x64",
        "--T",
        "0.2",
        "--dt",
        "0.01",
        "--plant",
        "m_h=2,l=0.12",
        "--plant-scale",
        "1",
    ]
    assert (
        main([*argv, "--actuator", "cart", "--gains", "10,5,1", "--beta-deg", "-10", "--out", str(out)]) == 0
    )
    assert np.load(out)["o"].dtype == np.float64
    # --plant values are the true ones; --plant-scale multiplies the masses and inertias not given.
    assert main(["simulate", "--T", "0.05", "--dt", "0.01", "--plant", "m_a=2.9", "--out", str(out)]) == 0
    plant = json.loads(str(np.load(out)["config"]))["plant"]
    assert plant["m_a"] == 2.9 and plant["m_h"] == 1.5 and plant["I_a"] == pytest.approx(0.035 * 1.5)


def test_simulate_runs_the_lqi_controller_and_says_so(tmp_path):
    out = tmp_path / "lqi.npz"
    assert (
        main(
            [
                "simulate",
                "--controller",
                "lqi",
                "--T",
                "0.2",
                "--dt",
                "0.01",
                "--no-figure",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    config = json.loads(str(np.load(out)["config"]))
    assert config["controller"] == "lqi" and config["gains"] is None
    assert config["nominal"]["m_a"] == 3.28  # the model the LQI was designed for


def test_a_robot_file_means_that_robot_unless_a_scale_is_asked_for(tmp_path):
    robot = tmp_path / "mine.toml"
    robot.write_text("[plant]\nm_h = 2.0\nI_a = 0.05\n")
    out = tmp_path / "run.npz"
    base = ["simulate", "--T", "0.05", "--dt", "0.01", "--robot", str(robot), "--out", str(out)]
    assert main(base) == 0
    config = json.loads(str(np.load(out)["config"]))
    assert config["plant"] == config["nominal"] and config["plant"]["m_h"] == 2.0
    assert main([*base, "--plant-scale", "1.5"]) == 0
    plant = json.loads(str(np.load(out)["config"]))["plant"]
    assert plant["m_h"] == 3.0 and plant["I_a"] == pytest.approx(0.075) and plant["r"] == 0.18


FIGURES = ("position", "position_error", "velocity", "omega_error", "theta_a", "omega_a", "tau")


def test_reproduce_writes_figures_and_summary(tmp_path, capsys):
    argv = ["reproduce", "--T", "1", "--dt", "0.01", "--torque-limit", "20", "--no-progress"]
    assert main([*argv, "--no-animation", "--out", str(tmp_path)]) == 0
    for name in FIGURES:
        assert (tmp_path / f"{name}.png").stat().st_size > 10_000, name
        assert (tmp_path / f"{name}.pdf").read_bytes().startswith(b"%PDF"), name
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary) == {"fixed_point", "linear_velocity", "sinusoidal", "units", "config"}
    assert summary["units"]["ise"] == "m^2 s" and summary["config"]["hardware"]["delay_periods"] == 0
    config = json.loads((tmp_path / "config.json").read_text())
    assert config["scenarios"]["sinusoidal"]["T"] == 1.0 and config == summary["config"]
    for name in ("fixed_point", "linear_velocity", "sinusoidal"):
        row = summary[name]
        assert SUMMARY_KEYS <= set(row) and 0 < row["max_abs_tau"] <= 20.0
        # An overshoot is a set-point notion: the moving references report no peak.
        assert ("peak_position" in row) == (name == "fixed_point")
        assert row["rms_error"] == pytest.approx((row["ise"] / 1.0) ** 0.5, rel=1e-5)
        assert all(len(repr(v)) < 12 for v in row.values() if isinstance(v, float))  # rounded
    assert "fixed_point      ISE" in capsys.readouterr().out


def test_animate_draws_a_run_and_refuses_what_is_not_one(tmp_path, capsys):
    from PIL import Image

    run = tmp_path / "run.npz"
    assert main(["simulate", "--T", "1", "--dt", "0.01", "--out", str(run)]) == 0
    assert main(["animate", str(run), "--out", str(tmp_path / "run.gif")]) == 0
    with Image.open(tmp_path / "run.gif") as gif:
        assert gif.n_frames == 11 and gif.size[0] > 300  # 1 s at 10 frames per second
    assert "(11 frames at 10 per second, real time)" in capsys.readouterr().out
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    np.savez(tmp_path / "other.npz", x=np.arange(3))
    with np.load(run) as data:  # an all-NaN run (once "Axis limits cannot be NaN or Inf")
        np.savez(
            tmp_path / "nan.npz",
            **{k: data[k] for k in data.files if k != "o"},
            o=np.full_like(data["o"], np.nan),
        )
    capsys.readouterr()
    for argv, message in (
        ([str(tmp_path / "missing.npz")], "no such file"),
        ([str(tmp_path / "junk.npz")], "not an npz archive"),
        ([str(tmp_path / "other.npz")], "lacks t, o, theta_a, o_ref, config"),
        ([str(run), "--fps", "0"], "--fps must be between 1 and 60"),
        ([str(tmp_path / "nan.npz")], "no finite position to draw"),
    ):
        assert main(["animate", *argv, "--out", str(tmp_path / "x.gif")]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err
    assert main(["animate", str(run), "--out", str(tmp_path / "x.png")]) == 2
    assert not (tmp_path / "x.gif").exists() and not list(tmp_path.glob(".x*"))


@pytest.mark.parametrize("model", ["hoop", "sphere"])
def test_every_option_states_its_default(model):
    """--help tells a user what they get without the flag: each option's text names its default
    (the flags of the plant the command line names)."""
    import argparse

    from hoopjax.cli import build_parser

    parser = build_parser(["--model", model])
    subparsers = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    missing = []
    for name, sub in subparsers.choices.items():
        for action in sub._actions:
            if not action.option_strings or action.nargs == 0 or action.required:
                continue  # --help, on/off switches and required options have no default to state
            if "default" not in (action.help or ""):
                missing.append(f"{name} {action.option_strings[0]}")
    assert not missing, missing


BAD = [
    (["--plant", "m_h=-1"], "m_h must be positive"),
    (["--plant", "m_h=nan"], "m_h must be finite"),
    (["--plant", "I_h=0"], "I_h must be positive"),
    (["--plant", "I_a=inf"], "I_a must be finite"),
    (["--plant", "r=-0.1"], "r must be positive"),
    (["--plant", "l=0"], "l must be positive"),
    (["--plant", "m_a=0"], "m_a must be positive"),
    (["--actuator", "cart", "--plant", "l=0.18"], "l < r"),
    (["--dt", "0"], "dt must be positive"),
    (["--dt", "-0.01"], "dt must be positive"),
    (["--T", "0"], "T must be positive"),
    (["--T", "nan"], "T must be finite"),
    (["--beta-deg", "90"], "below 90 degrees"),
    (["--beta-deg", "-120"], "below 90 degrees"),
    (["--plant", "m_h"], "name=value"),
    (["--plant", "mass=2"], "unknown parameter"),
    (["--plant", "m_h=heavy"], "needs a number"),
    (["--plant-scale", "0"], "plant scale must be positive"),
    (["--gains", "1,2"], "3 comma-separated"),
    (["--gains", "a,b,c"], "3 comma-separated"),
    (["--gains", "1,2,nan"], "finite"),
    (["--gains=-1,7,4"], "kp must be positive"),
    (["--beta-deg", "abc"], "invalid float"),
    (["--actuator", "wheel"], "invalid choice"),
    (["--gains", "-16,7,4"], "write --flag=VALUE"),
    (["--plant", "m_h=1,m_h=2"], "m_h is given twice"),
    (["--T", "1e9", "--dt", "1e-3"], "more than a rollout can count"),
    (["--seed", "-1"], "--seed must be a whole number in [0, 2^63)"),
    (["--n", "5"], "unrecognized arguments: --n"),  # no prefix of --noise
    (["--controller", "lqi", "--gains", "1,2,3"], "the LQI controller has none"),
    # once a warning and exit 0: a run that is NaN from its first step means nothing
    (["--plant-scale", "1e30"], "not finite from its first step"),
    (["--gains", "1e300,7,4"], "not finite from its first step"),
    (["--friction", "rolling=1e30"], "not finite from its first step"),
    (["--model", "wheel"], "invalid choice: 'wheel'"),
    (["--psi-deg", "30"], "unrecognized arguments: --psi-deg"),  # the sphere's, not the hoop's
    (["--see", "5"], "unrecognized arguments: --see"),  # nor of --seed
]


@pytest.mark.parametrize("extra,message", BAD, ids=[" ".join(b[0]) for b in BAD])
def test_bad_input_is_one_line_exit_2(tmp_path, capsys, extra, message):
    out = tmp_path / "x.npz"
    code = main(["simulate", "--T", "0.05", "--dt", "0.01", *extra, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("hoopjax simulate: error:"), err
    assert message in err
    assert not out.exists()


def test_bad_output_path_and_missing_command(tmp_path, capsys):
    assert main(["simulate", "--out", str(tmp_path / "x.csv")]) == 2
    assert main([]) == 2
    assert main(["simulate"]) == 2  # --out is required
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all("error:" in line for line in err)


@pytest.mark.parametrize(
    "extra,message",
    [(["--beta-deg", "40"], "no equilibrium"), (["--plant", "I_a=0.001,l=0.17"], "changes sign")],
)
def test_warnings_are_one_line_and_not_errors(tmp_path, capsys, extra, message):
    out = tmp_path / "x.npz"
    assert main(["simulate", "--T", "0.05", "--dt", "0.01", *extra, "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert message in err and err.startswith("hoopjax: warning:")
    assert out.exists()


def test_console_script_reports_without_traceback(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "hoopjax", "simulate", "--dt", "0", "--out", str(tmp_path / "x.npz")],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1


NO_JAX = r"""
import builtins, sys
real = builtins.__import__
def guard(name, *args, **kwargs):
    if name.split(".")[0] in ("jax", "jaxlib", "optax"):
        raise ImportError(f"{name} is not importable in this test")
    return real(name, *args, **kwargs)
builtins.__import__ = guard
from hoopjax.cli import main
raise SystemExit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize(
    "command",
    ["", "simulate", "reproduce", "animate", "sweep", "bench", "conditions", "export", "tune", "falsify",
     "simulate --model sphere", "sweep --model sphere"],
)  # fmt: skip
def test_help_needs_no_jax(command):
    """--help answers at once: nothing imports JAX until a command runs (the sphere's flags too)."""
    args = [*command.split(), "--help"]
    proc = subprocess.run([sys.executable, "-c", NO_JAX, *args], capture_output=True, text=True)
    assert proc.returncode == 0 and "usage: hoopjax" in proc.stdout, proc.stderr


def test_the_jax_free_defaults_agree_with_what_they_name():
    """defaults.py is read without JAX; what it names is defined elsewhere too."""
    from hoopjax.core import SCENARIO_REFERENCES
    from hoopjax.plants.hoop import defaults
    from hoopjax.plants.hoop.scenarios import SCENARIOS

    assert defaults.SCENARIOS == tuple(SCENARIO_REFERENCES) == SCENARIOS
    from hoopjax.plants.hoop import ACTUATORS, PARAM_FIELDS, Friction, Noise

    assert tuple(defaults.PARAMETER_UNITS) == PARAM_FIELDS and defaults.ACTUATORS == ACTUATORS
    assert defaults.NOISE_CHANNELS == Noise._fields
    assert defaults.FRICTION_FIELDS == tuple(f.name for f in dataclasses.fields(Friction))


def test_a_robot_file_takes_the_tables_of_the_plant_it_names(tmp_path):
    """[plant] keys are the named plant's parameters; the model key is read before the tables."""
    from hoopjax import robot

    path = tmp_path / "r.toml"
    path.write_text("[plant]\nm_a = 2.0\nmodel_mass = 1.0\n")
    with pytest.raises(ValueError, match=r"\[plant\]: unknown key 'model_mass'; known: m_h, I_h, r, m_a"):
        robot.load_robot(path)
    path.write_text('model = "hoop"\n[plant]\nm_a = 2.0\n')
    settings = robot.load_robot(path)
    assert settings.model == "hoop" and settings.plant == {"m_a": 2.0}
    path.write_text('model = "sphere-x"\n[plant]\nm_a = 2.0\n')
    with pytest.raises(ValueError, match="model must be one of hoop"):
        robot.load_robot(path)


def test_simulate_reports_a_runaway_in_words(tmp_path, capsys):
    """Beyond the equilibrium incline the actuator runs away: the default 100 rad/s bound stops it."""
    out = tmp_path / "x.npz"
    assert main(["simulate", "--beta-deg", "60", "--T", "10", "--dt", "0.01", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "status: actuator speed bound" in captured.out and "rollout stopped at t =" in captured.err
    data = np.load(out)
    assert int(data["metric_status"]) == 2 and np.abs(data["omega_a"]).max() <= 100.0


def test_a_horizon_that_is_not_a_whole_number_of_steps_is_rounded_with_a_warning(tmp_path, capsys):
    out = tmp_path / "x.npz"
    assert main(["simulate", "--T", "0.055", "--dt", "0.01", "--out", str(out)]) == 0
    assert "running 6 steps, T = 0.06 s" in capsys.readouterr().err
    assert np.load(out)["t"].shape == (7,)


def test_output_paths_are_checked_before_any_work(tmp_path, capsys):
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    (tmp_path / "run.npz").mkdir()
    cases = [
        (["simulate", "--out", ""], "needs a file name"),
        (["simulate", "--out", str(tmp_path / "run.npz")], "is a directory, not a file"),
        (["simulate", "--out", str(a_file / "x.npz")], "is a file, not a directory"),
        (["sweep", "--out", ""], "needs a directory name"),
        (["sweep", "--out", str(a_file)], "must be a directory"),
        (["reproduce", "--out", str(a_file / "d")], "is a file, not a directory"),
        (["bench", "--json", str(tmp_path)], "is a directory, not a file"),
        (["tune", "--out", str(a_file)], "must be a directory"),
        (["reproduce", "--out", str(a_file)], "must be a directory, got the file"),
        (["animate", str(a_file), "--out", str(a_file / "x.gif")], "is a file, not a directory"),
    ]
    for argv, message in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, (argv, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt", "run.npz"]  # nothing written


CLASSES = r"""
import contextlib, io, json, pathlib, sys
from hoopjax.cli import main
root = pathlib.Path(sys.argv[1])
(root / "file.txt").write_text("x")
(root / "bad").mkdir()
(root / "bad" / "checkpoint.npz").write_bytes(b"garbage")
cases = {
    "output path": ["sweep", "--out", ""],
    "output under a file": ["simulate", "--out", str(root / "file.txt" / "x.npz")],
    "seed": ["sweep", "--seed", "-1", "--out", str(root / "o1")],
    "step count": ["simulate", "--T", "1e9", "--dt", "1e-3", "--out", str(root / "o2.npz")],
    "memory": ["sweep", "--n", "2000000000", "--out", str(root / "o3")],
    "devices": ["sweep", "--cpu-devices", "100000", "--out", str(root / "o4")],
    "conditions": ["conditions", "--gains", "0,7,4"],
    "checkpoint": ["tune", "--resume", "--out", str(root / "bad")],
    "distributed": ["sweep", "--coordinator", "h:0", "--num-processes", "2", "--out", str(root / "o5")],
    "option-like value": ["simulate", "--gains", "-16,7,4", "--out", str(root / "o6.npz")],
    "repeated key": ["simulate", "--plant", "m_h=1,m_h=2", "--out", str(root / "o7.npz")],
    "robot file": ["sweep", "--robot", str(root / "file.txt"), "--out", str(root / "o8")],
    "run file": ["animate", str(root / "file.txt"), "--out", str(root / "o9.gif")],
}
report = {}
for name, argv in cases.items():
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except BaseException as exc:  # anything escaping main would be a traceback
            code = f"escaped {type(exc).__name__}: {exc}"
    report[name] = [code, err.getvalue()]
print(json.dumps(report))
"""


def test_every_class_of_bad_input_in_a_fresh_process(tmp_path):
    """One fresh interpreter, one case per class: exit 2, one line, nothing escapes, nothing written."""
    proc = subprocess.run([sys.executable, "-c", CLASSES, str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    for name, (code, err) in json.loads(proc.stdout).items():
        assert code == 2 and err.count("\n") == 1 and ": error: " in err, (name, code, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad", "file.txt"]


def test_compiled_programs_are_cached_between_runs_unless_asked_not_to(tmp_path):
    import os
    import subprocess
    import sys

    argv = [sys.executable, "-m", "hoopjax", "simulate", "--T", "0.05", "--dt", "0.01", "--no-figure"]
    for name, extra in (("on", []), ("off", ["--no-compile-cache"])):
        env = dict(os.environ, HOOPJAX_CACHE_DIR=str(tmp_path / name))
        run = subprocess.run([*argv, *extra, "--out", str(tmp_path / f"{name}.npz")], env=env,
                             capture_output=True, text=True, timeout=120, check=False)  # fmt: skip
        assert run.returncode == 0, run.stderr
    assert any((tmp_path / "on").iterdir()) and not (tmp_path / "off").exists()


def test_an_output_that_is_an_input_is_refused_and_the_input_kept(tmp_path, capsys):
    robot = tmp_path / "r.npz"
    robot.write_bytes(b"keep me")
    run = tmp_path / "run.gif"
    run.write_bytes(b"keep me too")
    for argv, flag in (
        (["simulate", "--T", "0.05", "--dt", "0.01", "--robot", str(robot), "--out", str(robot)], "--robot"),
        (["animate", str(run), "--out", str(run)], "RUN.npz"),
        (["bench", "--robot", str(robot), "--json", str(robot)], "--robot"),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"is also the input {flag}" in err, err
    assert robot.read_bytes() == b"keep me" and run.read_bytes() == b"keep me too"


def test_a_full_disk_is_one_line_and_exit_1(tmp_path, capsys, monkeypatch):
    import errno

    import hoopjax._io

    def full(path, **arrays):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(hoopjax._io, "atomic_savez", full)
    out = tmp_path / "run.npz"
    assert main(["simulate", "--T", "0.05", "--dt", "0.01", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left on device" in err and "no file is left half-written" in err


def test_top_level_help_is_plain_text(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    assert "``" not in capsys.readouterr().out


def test_ctrl_c_ends_a_command_with_one_line_and_exit_130(tmp_path):
    """The console script under SIGINT (a terminal's Ctrl-C) mid-sweep: exit 130, one line,
    no crash, nothing written. (It once died by a segmentation fault in 8 of 12 interrupts.) At
    once: the signal comes 8 s in, inside one XLA call of the sweep (its first chunk runs for over
    a minute), which the main thread's handler once waited for."""
    import signal
    import time

    out = tmp_path / "sweep"
    argv = [sys.executable, "-m", "hoopjax", "sweep", "--n", "200000", "--T", "40", "--no-progress",
            "--no-compile-cache", "--cpu-devices", "1", "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(8)  # JAX started, the program compiled and running
    proc.send_signal(signal.SIGINT)
    sent = time.monotonic()
    stdout, stderr = proc.communicate(timeout=60)
    assert time.monotonic() - sent < 5.0
    assert proc.returncode == 130, (proc.returncode, stderr)
    assert stderr == "hoopjax sweep: interrupted\n" and stdout == ""
    assert not out.exists()


def test_model_flag_and_robot_file_model(tmp_path, capsys):
    robot = tmp_path / "robot.toml"
    robot.write_text('model = "hoop"\n')
    out = tmp_path / "run.npz"
    args = ["simulate", "--T", "0.05", "--dt", "0.01", "--no-figure", "--out", str(out)]
    assert main([*args, "--model", "hoop", "--robot", str(robot)]) == 0
    assert json.loads(str(np.load(out)["config"]))["model"] == "hoop"
    capsys.readouterr()
    assert main([*args, "--model", "sphere", "--robot", str(robot)]) == 2
    assert "--model sphere contradicts the robot file's model = 'hoop'" in capsys.readouterr().err


def test_a_reproduce_non_finite_from_the_first_step_writes_nothing(tmp_path, capsys):
    out = tmp_path / "r"
    argv = [
        "reproduce",
        "--T",
        "0.05",
        "--dt",
        "0.01",
        "--plant-scale",
        "1e30",
        "--no-animation",
        "--no-progress",
    ]
    assert main([*argv, "--out", str(out)]) == 2
    assert "fixed_point: the loop is not finite from its first step" in capsys.readouterr().err
    assert not out.exists() or not any(p for p in out.iterdir() if p.name != ".hoopjax-results")
    # the failed run left no result kind behind that would refuse another command
    assert main(["sweep", "--n", "8", "--T", "0.05", "--dt", "0.01", "--no-progress", "--out", str(out)]) == 0
