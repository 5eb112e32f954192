"""Identification from logs: the prediction, its Jacobian, recovery of known parameters, the
confounded sets, the delay scan, the command and its bad input."""

import json
import os
import pathlib

import numpy as np
import pytest
import tomllib
from conftest import without_a_device_count

from hoopjax import plants
from hoopjax.cli import main
from hoopjax.logs import Log, read_log, write_log

ROOT = pathlib.Path(__file__).resolve().parent.parent
EXAMPLE_ROBOT = ROOT / "hoopjax" / "robots" / "gearmotor_hoop.toml"
HOOP = plants.load("hoop")
NOISE = {"o": 1e-3, "omega": 0.02, "theta_a": 2e-3, "omega_a": 0.02}
RATE, DT, T = 100.0, 1e-3, 3.0
#: The parameters the cheap tests identify (one compiled program for all of them), true values.
TRUTH = {"I_h": 0.021, "I_a": 0.035, "beta_deg": 20.0}


@pytest.fixture(scope="module")
def closed_loop_log():
    """(system, log, trajectory, rows): 3 s of the paper's closed loop at 100 Hz on the nominal
    robot on a 20 deg incline, each row the command applied from it and the states with noise."""
    from hoopjax.core import Hardware, TorqueSource, sampled
    from hoopjax.plants.hoop.scenarios import paper_scenario

    hardware = Hardware(actuator=TorqueSource(), sensors=None, friction=None, timing=sampled(RATE, DT))
    scenario = paper_scenario("fixed_point", plant_scale=1.0, hardware=hardware, T=T, dt=DT)
    trajectory = scenario.run(dtype="float64")
    rows = np.arange(0, trajectory.t.shape[0] - 1, round(1 / (RATE * DT)))
    rng = np.random.default_rng(7)
    columns = {"tau": np.asarray(trajectory.command)[rows]}
    for name, sigma in NOISE.items():
        columns[name] = np.asarray(getattr(trajectory.states, name))[rows] + sigma * rng.normal(
            size=rows.size
        )
    return scenario.system, Log(np.asarray(trajectory.t)[rows], columns, "synthetic"), trajectory, rows


def test_the_prediction_is_the_rollout_of_the_replayed_commands(closed_loop_log):
    """held_response from a row's true state, under the logged commands, equals the closed
    loop's own states at the following rows (the same RK4 steps, float64)."""
    import jax.numpy as jnp

    from hoopjax.core import held_response

    system, log, trajectory, rows = closed_loop_log
    states = trajectory.states
    x0 = system.plant.initial_state(type(states)(*(getattr(states, f)[0] for f in states._fields)))
    predicted = held_response(system, x0, jnp.asarray(log.columns["tau"][:-1]), jnp.diff(log.t), 10)
    for name in ("o", "omega", "theta_a", "omega_a"):
        np.testing.assert_allclose(
            np.asarray(getattr(predicted, name)),
            np.asarray(getattr(states, name))[rows[1:]],
            rtol=0,
            atol=1e-11,
            err_msg=name,
        )


def _problem(system, log, names):
    from hoopjax.identify import ShootingProblem, cut, resolve_parameters
    from hoopjax.identify._identify import _guess_states

    parameters, system = resolve_parameters(HOOP, names, system)
    channels = tuple(NOISE)
    segments = cut([log], channels, "tau", 50)
    template, X0 = _guess_states(HOOP, system.plant, [log], channels, segments)
    return ShootingProblem(system, parameters, channels, segments, 10, template), X0


def test_the_jacobian_equals_central_differences(closed_loop_log):
    from hoopjax.identify._parameters import Parameter

    system, log, _, _ = closed_loop_log
    problem, X0 = _problem(system, log, list(TRUTH))
    assert isinstance(problem.parameters[0], Parameter)
    sigma = np.array(list(NOISE.values()))
    scale = np.array([1e-3, 0.02, 2e-3, 0.02])
    c0 = np.array([p.coordinate(p.value_in(problem.system)) for p in problem.parameters])
    z = np.concatenate([c0 + 0.05, X0.ravel()])
    _, A, g, _ = problem.normal_equations(z, sigma, scale)

    def flat(z):
        r, d = problem.residuals(z, sigma, scale)
        return np.concatenate([r.ravel(), d.ravel()])

    h = 1e-6
    J = np.stack([(flat(z + h * e) - flat(z - h * e)) / (2 * h) for e in np.eye(z.size)], axis=1)
    np.testing.assert_allclose(A, J.T @ J, rtol=1e-5, atol=1e-6 * np.abs(A).max())
    np.testing.assert_allclose(g, J.T @ flat(z), rtol=1e-5, atol=1e-6 * np.abs(g).max())


def test_known_parameters_are_recovered_within_three_standard_errors(closed_loop_log):
    from hoopjax.identify import identify

    system, log, _, _ = closed_loop_log
    truth = TRUTH
    import dataclasses

    start = dataclasses.replace(
        system,
        plant=dataclasses.replace(
            system.plant, params=system.plant.params.replace(I_h=0.03, I_a=0.025), beta=0.0
        ),
    )
    result = identify(start, HOOP, [log], list(truth), segment=0.5, starts=1)
    for e in result.estimates:
        assert e.identifiable and abs(e.value - truth[e.name]) < 3 * e.std_error, e
        lo, hi = e.ci95
        assert lo < e.value < hi and e.std_error > 0
    for name, sigma in NOISE.items():  # the noise, estimated from the residuals
        assert 0.8 < result.noise[name] / sigma < 1.2, name
    assert 0.9 < result.scale < 1.1 and result.confounded == ()


def test_quantized_measurements_weighted_by_their_counts_recover_the_truth(closed_loop_log):
    """The angles read by 4096-count encoders (o as the hoop angle's counts times r) and no other
    noise: given the counts, those channels are weighted by q^2/12 and the estimates hold."""
    from hoopjax.identify import identify

    system, log, trajectory, rows = closed_loop_log
    q = 2 * np.pi / 4096
    quantized = dict(log.columns)
    quantized["o"] = -0.18 * q * np.round(-np.asarray(trajectory.states.o)[rows] / 0.18 / q)
    quantized["theta_a"] = q * np.round(np.asarray(trajectory.states.theta_a)[rows] / q)
    result = identify(system, HOOP, [Log(log.t, quantized, "quantized")], list(TRUTH), segment=0.5, starts=1,
                      encoder_counts=4096, noise={"o": 1e-12, "theta_a": 1e-12})  # fmt: skip
    assert result.noise["theta_a"] == pytest.approx(q / np.sqrt(12), rel=1e-6)
    for e in result.estimates:
        assert abs(e.value - TRUTH[e.name]) < 3 * e.std_error, e


def test_the_standard_errors_match_the_spread_over_noise_seeds(closed_loop_log):
    """Over 12 noise seeds the estimates scatter as their standard errors say (the mean standard
    error within a factor 1.6 of the estimates' standard deviation, whose own sampling error at 12
    seeds is about 20 %); the experiment with 50 seeds measures the interval coverage."""
    from hoopjax.identify import identify

    system, log, trajectory, rows = closed_loop_log
    estimates, errors = [], []
    for seed in range(12):
        rng = np.random.default_rng(100 + seed)
        columns = dict(log.columns)
        for name, sigma in NOISE.items():
            columns[name] = np.asarray(getattr(trajectory.states, name))[rows] + sigma * rng.normal(
                size=rows.size
            )
        result = identify(
            system, HOOP, [Log(log.t, columns, f"seed {seed}")], list(TRUTH), segment=0.5, starts=1
        )
        estimates.append([e.value for e in result.estimates])
        errors.append([e.std_error for e in result.estimates])
    ratio = np.mean(errors, axis=0) / np.std(estimates, axis=0, ddof=1)
    assert np.all((ratio > 1 / 1.6) & (ratio < 1.6)), ratio


def test_a_confounded_set_is_named_with_the_combinations_the_log_determines(closed_loop_log):
    from hoopjax.identify import identify

    system, log, _, _ = closed_loop_log
    result = identify(system, HOOP, [log], ["m_h", "m_a", "I_a", "l"], segment=0.5, starts=1)
    assert [e.identifiable for e in result.estimates] == [False] * 4
    assert all(e.value is None and e.std_error is None for e in result.estimates)
    assert sum(e.held for e in result.estimates) == 1
    (group,) = result.confounded
    assert group["parameters"] == ["m_h", "m_a", "I_a", "l"]
    combos = {c["combination"]: c for c in result.combinations}
    truth = {"m_h + m_a": 4.28, "m_a l": 3.28 * 0.14, "I_a + m_a l^2": 0.035 + 3.28 * 0.14**2}
    assert set(combos) == set(truth)
    for text, value in truth.items():
        assert abs(combos[text]["value"] - value) < 4 * combos[text]["std_error"], text


def test_a_late_command_is_found_by_the_delay_scan(closed_loop_log):
    """A log whose commands are written two rows early (each command's row is two before the one
    it was applied from) is fitted best with a delay of two rows."""
    from hoopjax.identify import identify

    system, log, _, _ = closed_loop_log
    early = dict(log.columns, tau=np.concatenate([log.columns["tau"][2:], np.zeros(2)]))
    result = identify(
        system,
        HOOP,
        [Log(log.t, early, "early")],
        list(TRUTH),
        segment=0.5,
        starts=1,
        delay="auto",
        max_delay=3,
    )
    assert result.delay == 2 and min(result.delay_costs, key=result.delay_costs.get) == 2
    assert result.delay_costs[2] < 0.1 * min(result.delay_costs[d] for d in (0, 1, 3))


@pytest.fixture(scope="module")
def example_log(tmp_path_factory):
    """The first 2 s of the shipped example log."""
    log = read_log(ROOT / "hoopjax" / "robots" / "gearmotor_hoop_log.csv")
    path = tmp_path_factory.mktemp("logs") / "first.csv"
    write_log(path, log.t[:401], {k: v[:401] for k, v in log.columns.items()}, comment="first 2 s")
    return path


def test_identify_writes_its_result_and_a_robot_file_every_command_reads(closed_loop_log, tmp_path, capsys):
    """The command on the synthetic log with a confounded set (the programs of the test above:
    the same log, segments and parameters)."""
    from hoopjax import robot

    _, log, _, _ = closed_loop_log
    path = tmp_path / "log.csv"
    write_log(path, log.t, log.columns, comment="synthetic")
    robot_file = tmp_path / "robot.toml"
    robot_file.write_text("control_rate = 100.0\nencoder_counts = 4096\n\n[plant]\nm_h = 1.0\n")
    out = tmp_path / "id"
    args = ["identify", str(path), "--robot", str(robot_file), "--params", "m_h,m_a,I_a,l",
            "--beta-deg", "20", "--segment", "0.5", "--starts", "1", "--no-progress", "--out", str(out),
            "--validate", str(path)]  # fmt: skip
    assert main(args) == 0
    printed = capsys.readouterr()
    assert "cannot separate m_h, m_a, I_a, l" in printed.err and "m_a l = 0.459" in printed.out
    record = json.loads((out / "identify.json").read_text())
    assert record["parameters"]["m_h"]["value"] is None and not record["parameters"]["m_h"]["identifiable"]
    assert record["parameters"]["l"]["unit"] == "m" and record["config"]["delay"] == 0
    combinations = {c["combination"] for c in record["determined_combinations"]}
    assert combinations == {"m_h + m_a", "m_a l", "I_a + m_a l^2"}
    assert set(record["channels"]) == set(NOISE) and record["channels"]["o"]["unit"] == "m"
    v = record["validation"]
    assert v["prediction_rms_identified"]["o"] <= 1.01 * v["prediction_rms_start"]["o"]
    assert {p.name for p in out.iterdir()} >= {"identify.json", "robot.toml", "fit.png", "intervals.png"}
    identified = tomllib.loads((out / "robot.toml").read_text())
    assert identified["control_rate"] == 100.0 and identified["encoder_counts"] == 4096
    assert abs(identified["plant"]["m_h"] + identified["plant"]["m_a"] - 4.28) < 0.01
    # The identified robot file is a robot file: every command reads it through this.
    settings = robot.load_robot(out / "robot.toml")
    robot.resolve(settings, 1e-3)
    assert settings.plant["l"] > 0


def test_a_fit_split_over_two_devices_equals_the_fit_on_one(example_log, tmp_path):
    """The segments split over two CPU devices (a fresh interpreter, the device count set before
    JAX starts) give this process's one-device estimates to 1e-6 of a standard error."""
    import subprocess
    import sys

    records = []
    for devices in (1, 2):
        out = tmp_path / f"on{devices}"
        args = ["identify", str(example_log), "--robot", str(EXAMPLE_ROBOT), "--params", "I_h,beta_deg",
                "--segment", "0.5", "--starts", "1", "--no-figure", "--no-progress", "--cpu-devices",
                str(devices), "--out", str(out)]  # fmt: skip
        if devices == 1:
            assert main(args) == 0
        else:
            # Without a device count in XLA_FLAGS: one set here would win over --cpu-devices.
            env = without_a_device_count(dict(os.environ))
            run = subprocess.run(
                [sys.executable, "-m", "hoopjax", *args],
                check=True,
                capture_output=True,
                timeout=300,
                env=env,
            )
            assert b"is ignored" not in run.stderr  # the device count was not overridden
        records.append(json.loads((out / "identify.json").read_text())["parameters"])
    for name, one in records[0].items():
        two = records[1][name]
        assert abs(two["value"] - one["value"]) <= 1e-6 * one["std_error"], name
        assert two["std_error"] == pytest.approx(one["std_error"], rel=1e-6)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            ["--coordinator", "localhost:1", "--num-processes", "2", "--process-id", "0"],
            "identify runs in one",
        ),
        (["--params", ","], "--params needs at least one parameter name"),
        (["--params", "I_a,mass"], "unknown parameter 'mass'"),
        (["--params", "I_a,I_a"], "I_a is named twice"),
        (["--params", "resistance"], "the robot has no DC motor"),
        (["--delay", "-1"], "--delay must not be negative"),
        (["--delay", "soon"], "--delay takes a whole number of rows or 'auto'"),
        (["--channels", "o,speed"], "unknown channel 'speed'"),
        (["--segment", "0"], "--segment must be a positive number"),
        (["--segment", "3"], "shorter than one segment"),
        (["--beta-deg", "95"], "--beta-deg must lie within"),
        (["--noise", "o=-1"], "the noise of o must be positive"),
        (["--starts", "0"], "--starts"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(example_log, tmp_path, capsys, extra, message):
    out = tmp_path / "id"
    assert main(["identify", str(example_log), "--no-progress", "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1, err
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t,tau,o\n0,0,0\n0,1,0\n", "strictly increasing"),
        ("t,tau,o\n0,0,0\n1,1,2000\n", "column 'o' is 2000 at row 2, beyond the 1000"),
        ("t,tau,theta_a\n0,5e4,0\n1,1,0\n", "column 'tau' is 50000 at row 1"),
        ("t,tau,o\n", "at least 2 rows"),
        ("t,o\n0,0\n1,0\n", "needs the command column tau"),
    ],
)
def test_a_bad_log_is_one_line_and_writes_nothing(tmp_path, capsys, text, message):
    bad = tmp_path / "bad.csv"
    bad.write_text(text)
    out = tmp_path / "id"
    assert main(["identify", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1, err
    assert not out.exists() or not any(out.iterdir())


def _record(**parameters):
    return {"config": {"model": "hoop"}, "parameters": parameters}


def test_a_box_from_an_identification_spans_k_standard_errors_about_the_estimates():
    import math

    from hoopjax.plants.hoop import pendulum
    from hoopjax.plants.hoop.distributions import box_from

    record = _record(
        I_a={"value": 0.04, "std_error": 0.002, "identifiable": True},
        m_h={"value": None, "std_error": None, "identifiable": False},
        viscous={"value": 0.02, "std_error": 0.001, "identifiable": True},  # hardware, not the box's
    )
    box = box_from(record, 2.0, 10.0, nominal=pendulum())
    assert box.nominal.I_a == 0.04 and box.nominal.m_h == pendulum().m_h
    ((name, (lo, hi)),) = box.factors
    assert name == "I_a" and math.isclose(lo, math.exp(-0.1)) and math.isclose(hi, math.exp(0.1))
    assert box.beta == (-math.radians(10.0), math.radians(10.0))
    for bad, message in (
        ({"config": {"model": "sphere"}, "parameters": {}}, "of the model 'sphere'"),
        (_record(I_a={"value": -1.0, "std_error": 0.1, "identifiable": True}), "finite positive value"),
    ):
        with pytest.raises(ValueError, match=message):
            box_from(bad)
    with pytest.raises(ValueError, match="positive number of standard errors"):
        box_from(record, 0.0)


def test_tuning_and_sweeps_take_the_box_of_an_identification(tmp_path, capsys):
    from tuning.problem import TuningProblem

    record = _record(I_a={"value": 0.04, "std_error": 0.002, "identifiable": True})
    path = tmp_path / "identify.json"
    path.write_text(json.dumps(record))
    out = tmp_path / "sweep"
    assert main(["sweep", "--box-from", str(path), "--box-k", "1", "--n", "8", "--T", "0.5", "--no-progress",
                 "--out", str(out)]) == 0  # fmt: skip
    summary = json.loads((out / "summary.json").read_text())
    assert summary["spread"] is None
    assert summary["box_from"]["factors"]["I_a"][1] == pytest.approx(np.exp(0.05), rel=1e-5)
    results = np.load(out / "results.npz")
    assert np.all(np.abs(results["I_a"] / 0.04 - 1) <= 0.0513) and np.all(results["m_h"] == 1.0)
    from hoopjax.plants.hoop.distributions import box_from

    box = box_from(record, 1.0)
    assert TuningProblem(box=box).distribution is box
    capsys.readouterr()
    for args, message in (
        (["--spread", "0.2"], "--box-from sets the box; drop --spread"),
        (["--box-k", "-1"], "--box-k must be a positive number"),
    ):
        assert (
            main(
                ["falsify", "--gains", "16,7,4", "--box-from", str(path), *args, "--out", str(tmp_path / "f")]
            )
            == 2
        )
        assert message in capsys.readouterr().err
    (tmp_path / "bad.json").write_text("{")
    assert main(["sweep", "--box-from", str(tmp_path / "bad.json"), "--out", str(tmp_path / "s2")]) == 2
    assert "not a readable identify.json" in capsys.readouterr().err


def test_excite_designs_a_command_log_that_beats_its_start_within_the_limits(tmp_path, capsys):
    out = tmp_path / "excite.csv"
    args = ["excite", "--T", "2", "--rate", "50", "--harmonics", "4", "--iters", "12", "--torque-limit", "4",
            "--travel-limit", "0.5", "--no-progress", "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    record = json.loads(out.with_suffix(".json").read_text())
    designed = record["signals"]["designed"]
    assert designed["max_travel_m"] <= 0.5 and designed["log_det"] >= record["history"][0]["log_det"]
    assert set(record["signals"]) == {"designed", "chirp", "prbs"}
    log = read_log(out)
    assert len(log) == 100 and np.max(np.abs(log.columns["tau"])) <= 4.0 and set(log.columns) == {"tau"}
    errors = designed["predicted_std_error"]
    assert set(errors) == {"I_h", "I_a", "beta_deg"} and errors["beta_deg"]["unit"] == "deg"
    capsys.readouterr()
    for extra, message in (
        ([], "give --torque-limit"),
        (["--torque-limit", "4", "--T", "0"], "--T must be positive"),
        (["--torque-limit", "4", "--T", "1", "--rate", "10"], "is too slow for the multisine"),
        (["--torque-limit", "4", "--params", "volume"], "unknown parameter 'volume'"),
    ):
        bad = tmp_path / "bad.csv"
        assert main(["excite", "--no-progress", "--out", str(bad), *extra]) == 2
        assert message in capsys.readouterr().err and not bad.exists()
