"""The hardware in the loop: identity with the ideal loop, hold and delay, motor power balance,
sensors, gradients, the second controller, robot files and bad input."""

import json
import pathlib

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import OPTIMIZED, QUICK_EMITTER, central_differences

import hoopjax as hj
from hoopjax.cli import main
from hoopjax.model import dynamics, lagrangian
from hoopjax.plants.hoop.scenarios import SCENARIOS, paper_scenario
from hoopjax.simulation import PlantState, State, closed_loop, plant_response, rollout

ROOT_DIR = pathlib.Path(__file__).resolve().parent.parent
F64 = jnp.float64
GOLDEN = json.loads((ROOT_DIR / "tests" / "data" / "legacy_golden.json").read_text())
ROBOT = ROOT_DIR / "hoopjax" / "robots" / "gearmotor_hoop.toml"
X0 = State(*(jnp.asarray(v, F64) for v in hj.PAPER_INITIAL_STATE))


def f64(tree):
    return jax.tree_util.tree_map(lambda x: jnp.asarray(x, F64), tree)


def test_every_feature_off_reproduces_the_ideal_loop():
    """The paper's scenarios, 30 s at dt = 1 ms in float64, equal results computed before the
    loop was made of components (tests/data/legacy_golden.json) to 1e-12 compiled as a user's. The
    suite's quick compile (conftest.py) rounds differently: up to 3e-12 after 30,000 steps; with
    its quick loop emitter too, 2e-11, and the torque near its zeros to 5e-11 of its largest value
    (measured: 1.9e-10 N m where it is 1.03 N m)."""
    rtol = 1e-12 if OPTIMIZED else 5e-11 if QUICK_EMITTER else 1e-11
    for name in SCENARIOS:
        tr = paper_scenario(name).run(dtype="float64")
        for key, value in GOLDEN[f"{name}/metrics"].items():
            np.testing.assert_allclose(float(getattr(tr.metrics, key)), value, rtol=rtol, err_msg=key)
        idx = np.arange(0, tr.t.shape[0], 997)
        for field in ("o", "omega", "theta_a", "omega_a", "o_int"):
            np.testing.assert_allclose(np.asarray(getattr(tr.states, field))[idx], GOLDEN[f"{name}/{field}"],
                                       rtol=rtol, atol=1e-12, err_msg=field)  # fmt: skip
        tau = np.asarray(GOLDEN[f"{name}/tau"])
        atol = rtol * np.max(np.abs(tau)) if QUICK_EMITTER and not OPTIMIZED else 0.0
        np.testing.assert_allclose(np.asarray(tr.tau)[idx], tau, rtol=rtol, atol=atol)


def test_external_hoop_torque_and_rotor_inertia_match_the_lagrangian():
    rng = np.random.default_rng(3)
    closed = jax.jit(dynamics.loaded_accelerations)
    derived = jax.jit(lagrangian.accelerations)
    worst = 0.0
    for _ in range(100):
        plant = hj.pendulum().scaled(rng.uniform(0.5, 2.0)).replace(l=rng.uniform(0.05, 0.3))
        theta, theta_a, omega, omega_a, tau, q = rng.normal(size=6) * np.array([3, 3, 5, 20, 10, 3])
        j_r, beta = rng.uniform(0.0, 0.1), rng.uniform(-1.0, 1.0)
        a = np.array(closed(plant, beta, theta_a, omega_a, tau, q, j_r))
        b = np.array(derived(plant, beta, theta, theta_a, omega, omega_a, tau, q, j_r))
        worst = max(worst, np.abs(a - b).max() / max(1.0, np.abs(b).max()))
    assert worst < 1e-12, worst


class Scripted(hj.AbstractController):
    """A test controller: at its j-th control instant it commands sequence[j] (N m).

    Its state counts instants: it grows by 1/period per second, one per forward-Euler step.
    """

    def __init__(self, sequence, period):
        self.sequence, self.period = jnp.asarray(sequence, F64), period

    def init(self, x0):
        return jnp.zeros((), F64)

    def evaluate(self, state, y, ref):
        index = jnp.minimum(jnp.round(state).astype(jnp.int32), self.sequence.shape[0] - 1)
        return self.sequence[index], jnp.ones((), F64) / self.period


jax.tree_util.register_pytree_node(
    Scripted, lambda c: ((c.sequence,), c.period), lambda period, leaves: Scripted(*leaves, period)
)


@pytest.mark.parametrize("period_steps,delay", [(1, 0), (3, 0), (3, 2)])
def test_zero_order_hold_and_delay_apply_the_hand_computed_sequence(period_steps, delay):
    dt, n = 0.01, 14
    commands = np.arange(1.0, 8.0)
    scripted = Scripted(commands, period_steps * dt)
    system = f64(closed_loop(hj.pendulum(), scripted, hj.fixed_point(), 0.0)).with_hardware(
        hj.Hardware(timing=hj.Timing(period_steps=period_steps, delay=delay))
    )
    tr, _ = rollout(system, X0, dt, n, record=True)
    # By hand: at step k the latest instant is j = k // m; its command arrives d periods later.
    hand = [0.0 if k // period_steps - delay < 0 else commands[min(k // period_steps - delay, 6)]
            for k in range(n + 1)]  # fmt: skip
    np.testing.assert_array_equal(np.asarray(tr.command), hand)
    np.testing.assert_array_equal(np.asarray(tr.tau), hand)  # an ideal source applies it exactly


def test_delay_shifts_the_command_by_whole_periods():
    dt, n, m = 0.01, 40, 2
    shapes = []
    for delay in (0, 3):
        ref = hj.sinusoidal(0.5, 2.0)
        system = f64(closed_loop(hj.pendulum(), hj.Controller(), ref, 0.0)).with_hardware(
            hj.Hardware(timing=hj.Timing(period_steps=m, delay=delay))
        )
        tr, _ = rollout(system, X0, dt, n, record=True)
        shapes.append(np.asarray(tr.command))
    undelayed, delayed = shapes
    np.testing.assert_array_equal(delayed[: 3 * m], 0.0)
    # The first command, computed from the same initial state, arrives exactly 3 periods later
    # (later ones differ: the plant has moved differently meanwhile; tested exactly above).
    assert delayed[3 * m] == undelayed[0] and undelayed[0] != 0.0
    np.testing.assert_array_equal(delayed[3 * m : 4 * m], undelayed[:m])  # and is held for a period


def test_motor_power_balance_against_the_lagrangian_energy():
    """V I = R I^2 + d/dt(L I^2/2) + gearbox and friction losses + dE/dt, at random states (float64)."""
    rng = np.random.default_rng(7)
    motor = hj.DCMotor(inductance=8e-4, inductive=True)
    friction = hj.Friction(viscous=0.02, coulomb=0.1, rolling=0.01)
    plant = hj.pendulum().scaled(1.3)
    system = f64(closed_loop(plant, hj.Controller(), hj.fixed_point(), 0.2)).with_hardware(
        hj.Hardware(actuator=motor, friction=friction)
    )
    j_r = float(motor.reflected_inertia())

    @jax.jit
    def residual(x, current, command):
        dx, di, sig = plant_response(system, x, current, command)
        p, beta = system.plant.params, system.plant.beta
        energy = lambda y: lagrangian.energy(p, beta, *y, rotor_inertia=j_r)  # noqa: E731
        _, de_dt = jax.jvp(energy, (tuple(x),), (tuple(dx),))
        w = x.omega - x.omega_a
        a = system.actuator
        copper = a.resistance * current**2
        magnetic = a.inductance * current * di
        gearbox = a.torque_constant * current * a.gear_ratio * w - sig.tau * w  # electromagnetic - joint
        e = friction.smoothing_speed
        joint = friction.viscous * w**2 + friction.coulomb * w * jnp.tanh(w / e)
        normal_load = dynamics.total_mass(p) * p.g * jnp.cos(beta)
        rolling = friction.rolling * normal_load * p.r * x.omega * jnp.tanh(x.omega / e)
        losses = copper + magnetic + gearbox + joint + rolling
        return sig.power_in - losses - de_dt, jnp.abs(sig.power_in) + jnp.abs(de_dt), gearbox

    worst, gearbox_losses = 0.0, []
    for _ in range(50):
        x = PlantState(*(jnp.asarray(v, F64) for v in rng.normal(size=4) * np.array([1, 5, 2, 10])))
        current, command = (jnp.asarray(v, F64) for v in rng.normal(size=2) * np.array([5, 8]))
        r, scale, gearbox = residual(x, current, command)
        worst = max(worst, abs(float(r)) / float(scale))
        gearbox_losses.append(float(gearbox))
    assert worst < 1e-9, worst
    # The gearbox only dissipates, whichever way the power flows (driving and back-driven states).
    assert min(gearbox_losses) >= 0.0 and max(gearbox_losses) > 1.0


def test_quasi_static_motor_follows_the_command_and_its_torque_speed_line():
    motor = f64(hj.DCMotor())
    gain = float(motor.efficiency * motor.gear_ratio * motor.torque_constant)
    for command, w in ((2.0, 5.0), (-3.0, 4.0)):  # driving, and back-driven by the joint
        out = motor.drive((), jnp.asarray(command, F64), jnp.asarray(w, F64))
        assert float(out.tau) == pytest.approx(command, rel=1e-7)  # unsaturated: the command
    back_driven = motor.drive((), jnp.asarray(-3.0, F64), jnp.asarray(4.0, F64)).current
    driving = motor.drive((), jnp.asarray(3.0, F64), jnp.asarray(4.0, F64)).current
    assert abs(float(back_driven)) == pytest.approx(float(driving) * float(motor.efficiency) ** 2, rel=1e-7)
    stall = motor.drive((), jnp.asarray(1e3, F64), jnp.asarray(1.0, F64))
    assert float(stall.tau) == pytest.approx(gain * float(motor.current_limit), rel=1e-7)  # current-limited
    w = 17.0  # volt-limited near no-load speed: tau = gain (V_max - k_e N w) / R
    fast = motor.drive((), jnp.asarray(1e3, F64), jnp.asarray(w, F64))
    line = (
        gain
        * float(motor.voltage_limit - motor.back_emf_constant * motor.gear_ratio * w)
        / float(motor.resistance)
    )
    assert float(fast.tau) == pytest.approx(line, rel=1e-7) and line < gain * float(motor.current_limit)


def test_sensor_noise_has_the_requested_mean_and_deviation():
    sigma = hj.Noise(o=2e-3, omega=0.05, theta_a=1e-3, omega_a=0.2)
    sensors = f64(hj.Sensors(noise=sigma))
    x = PlantState(*(jnp.asarray(v, F64) for v in (0.3, -1.0, 0.2, 4.0)))
    hoop = hj.Hoop(hj.pendulum())  # r = 0.18 m
    state = sensors.init(hoop, x)
    n = 20_000
    keys = jax.random.split(jax.random.key(11), n)
    y = jax.jit(jax.vmap(lambda k: sensors.measure(state, hoop, x, k, 0.01)[0]))(keys)
    for name, s in zip(("o", "omega", "theta_a", "omega_a"), sigma, strict=True):
        values = np.asarray(getattr(y, name))
        assert abs(values.mean() - float(getattr(x, name))) < 3 * s / np.sqrt(n), name
        assert abs(values.std() - s) < 3 * s / np.sqrt(2 * n), name
    channels = np.stack([np.asarray(getattr(y, k)) for k in ("o", "omega", "theta_a", "omega_a")])
    corr = np.corrcoef(channels)
    assert np.abs(corr - np.eye(4)).max() < 4 / np.sqrt(n)  # independent channels


def test_encoder_quantizes_angles_and_the_estimator_recovers_a_constant_speed():
    counts = 1024.0
    sensors = f64(hj.Sensors(encoder_counts=counts, velocity="estimated"))
    r, period = 0.18, 0.01
    x = PlantState(*(jnp.asarray(v, F64) for v in (0.0, 2.0, 0.0, -3.0)))
    hoop = hj.Hoop(hj.pendulum().replace(r=r))
    state = sensors.init(hoop, x)
    step = 2 * np.pi / counts
    for k in range(30):  # control instants t_k = k T_c, the first at t = 0 as in the loop
        t = k * period
        x = PlantState(jnp.asarray(-r * 2.0 * t, F64), x.omega, jnp.asarray(-3.0 * t, F64), x.omega_a)
        y, state = sensors.measure(state, hoop, x, jax.random.key(0), period)
        for angle in (-y.o / r, y.theta_a):
            assert abs(float(angle) / step - round(float(angle) / step)) < 1e-9
        if k == 0:  # no earlier reading: the estimate starts at the true initial speeds
            assert (float(y.omega), float(y.omega_a)) == (2.0, -3.0)
    # Quantized differences average to the true speeds within one count per period.
    assert abs(float(y.omega) - 2.0) <= step / period + 1e-9
    assert abs(float(y.omega_a) + 3.0) <= step / period + 1e-9


def realistic_cost(kind):
    """Tracking cost of a 1.5 s sampled rollout as a function of the gains (float64)."""
    nominal = hj.pendulum()
    if kind == "torque_limit":
        hardware = hj.Hardware(
            actuator=hj.TorqueSource(tau_max=20.0, smooth=True),
            sensors=hj.Sensors(noise=hj.Noise(1e-3, 1e-2, 1e-3, 1e-2)),
            timing=hj.Timing(period_steps=2, delay=1),
        )
    else:
        hardware = hj.Hardware(actuator=hj.DCMotor(smooth=True), timing=hj.Timing(period_steps=2, delay=0),
                               friction=hj.Friction(0.01, 0.05, 0.005))  # fmt: skip

    def cost(gains):
        system = f64(
            closed_loop(nominal.scaled(1.3), hj.Controller(hj.Gains(*gains), nominal), hj.sinusoidal(), 0.3)
        ).with_hardware(f64(hardware))
        return rollout(system, X0, 0.005, 300, record=False, key=jax.random.key(5))[1].ise

    return cost


@pytest.mark.parametrize("kind", ["torque_limit", "motor"])
def test_gradients_through_the_hardware_match_finite_differences(kind):
    cost = jax.jit(realistic_cost(kind))
    gains = jnp.array([16.0, 7.0, 4.0], F64)
    grad = np.asarray(jax.jit(jax.jacfwd(realistic_cost(kind)))(gains))
    fd = central_differences(cost, gains)
    np.testing.assert_allclose(grad, fd, rtol=1e-5)
    assert np.all(np.abs(grad) > 1e-6)


def test_lqi_riccati_solution_matches_scipy_and_stabilizes_the_nominal_robot():
    from scipy.linalg import solve_continuous_are

    from hoopjax.control import DEFAULT_Q, DEFAULT_R, linearization, solve_care

    A, B = linearization(hj.pendulum())
    Q, R = np.diag(DEFAULT_Q), np.array([[DEFAULT_R]])
    np.testing.assert_allclose(solve_care(A, B, Q, R), solve_continuous_are(A, B, Q, R), rtol=1e-9, atol=1e-9)
    K = hj.lqi().K
    assert np.all(np.linalg.eigvals(A - B @ K[None, :]).real < 0)
    tr = hj.simulate(hj.pendulum(), hj.lqi(), hj.fixed_point(), 0.2, T=40.0, dt=0.005, dtype="float64")
    assert int(tr.metrics.status) == 0 and float(tr.metrics.tail_max_abs_error) < 0.01


def test_throw_mode_and_custom_monitors():
    nominal = hj.pendulum()
    args = (nominal, hj.Controller(hj.Gains(), nominal), hj.fixed_point())
    with pytest.raises(hj.RolloutError, match="actuator speed bound"):
        with pytest.warns(hj.PlantWarning):
            hj.simulate(*args, np.radians(60.0), T=15.0, dt=0.01, omega_a_limit=100.0, throw=True)

    @jax.tree_util.register_static
    class Samples:
        """Counts the samples it saw while the rollout was alive."""

        def init(self, x0):
            return jnp.zeros((), jnp.int32)

        def update(self, acc, obs, alive):
            return acc + alive.astype(jnp.int32)

        def finish(self, acc, last, alive, dt):
            return acc + alive.astype(jnp.int32)

    system = f64(closed_loop(*args, 0.0))
    _, metrics = rollout(system, X0, 0.01, 25, record=False, monitors=(Samples(),))
    assert len(metrics.extra) == 1 and int(metrics.extra[0]) == 26
    assert isinstance(hj.Status(2).message, str) and hj.Status.SPEED.message == "actuator speed bound"


def test_shipped_robot_file_runs_a_sweep_and_records_its_configuration(tmp_path, capsys):
    code = main(
        ["sweep", "--robot", str(ROBOT), "--n", "8", "--T", "0.5", "--no-progress", "--out", str(tmp_path)]
    )
    assert code == 0, capsys.readouterr().err
    summary = json.loads((tmp_path / "summary.json").read_text())
    hw = summary["hardware"]
    assert hw["actuator"]["type"] == "dc_motor" and hw["control_rate_hz"] == pytest.approx(200.0)
    assert hw["delay_periods"] == 1 and hw["sensors"]["encoder_counts"] == 4096.0
    assert summary["dt"] == pytest.approx(0.0025) and summary["nominal"]["m_a"] == 3.28
    data = np.load(tmp_path / "results.npz")  # a motor has a supply: its energy is integrated
    assert np.all(np.isfinite(data["energy_in"])) and np.any(data["energy_in"] != 0)


BAD_HARDWARE = [
    (["--torque-limit", "0"], "--torque-limit must be positive"),
    (["--torque-limit", "nan"], "--torque-limit must be positive and finite"),
    (["--control-rate", "-5"], "--control-rate must be positive"),
    (["--control-rate", "300", "--dt", "0.0025"], "not a whole multiple of dt"),
    (["--delay", "2"], "a delay needs a control rate"),
    (["--control-rate", "100", "--delay", "-1"], "--delay must be a non-negative"),
    (["--noise", "o=0.01"], "need a sampled controller"),
    (["--control-rate", "100", "--noise", "o=-0.01"], "noise o must be non-negative"),
    (["--control-rate", "100", "--noise", "speed=1"], "unknown parameter 'speed'"),
    (["--control-rate", "100", "--encoder-counts", "0"], "--encoder-counts must be a whole number"),
    (["--control-rate", "100", "--encoder-counts", "100.5"], "counts per revolution (at least 1), got 100.5"),
    (["--torque-limit", "1e39", "--smooth-limit"], "too large to compute with"),
    (["--control-rate", "1e-12"], "more than a rollout can count"),
    (["--control-rate", "1", "--T", "0.5"], "the first command would arrive after the run"),
    (["--friction", "viscous=-1"], "viscous must be non-negative"),
    (["--velocity-filter", "0.01"], "needs velocity = estimated"),
    (["--control-rate", "1e9"], "is above 100000 Hz"),
    (["--T", "1e6", "--dt", "1e-3"], "GiB, more than half"),
]


@pytest.mark.parametrize("extra,message", BAD_HARDWARE, ids=[" ".join(b[0]) for b in BAD_HARDWARE])
def test_bad_hardware_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, extra, message):
    out = tmp_path / "x.npz"
    code = main(["simulate", "--T", "0.05", *extra, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and message in err, err
    assert not out.exists()


def test_bad_robot_and_motor_files(tmp_path, capsys):
    cases = {
        "torque_limit = 10\nspeed = 3\n": "unknown setting 'speed'",
        "[motor]\nresistance = -1.0\n": "resistance must be positive",
        "[motor]\nohms = 1.0\n": "unknown key 'ohms'",
        "[plant]\nm_a = 'heavy'\n": "must be a number",
        "delay = 1.5\ncontrol_rate = 100\n": "whole number",
        "actuator = 'wheel'\n": "actuator must be one of",
        "torque_limit = = 3\n": "line 1",
        "control_rate = 100\ndelay = inf\n": "must be finite",
        # the flag's bounds hold for the file too (these once divided by zero or escaped the bound)
        "control_rate = 0\n": "control_rate must be positive and finite",
        "control_rate = 1e300\n": "is above 100000 Hz",
        "control_rate = 1e9\n": "is above 100000 Hz",
        "torque_limit = -1\n": "torque_limit must be positive",
        "encoder_counts = 0\n": "encoder_counts must be a whole number of counts",
        "control_rate = 100\ndelay = -1\n": "delay must be a non-negative",
        "control_rate = 100\ncontrol-rate = 100\n": "given twice",
        "model = 'wheelbarrow'\n": "model must be one of hoop",
    }
    bad_bytes = tmp_path / "latin1.toml"
    bad_bytes.write_bytes("# r\xe9sistance\ntorque_limit = 1\n".encode("latin-1"))
    assert main(["sweep", "--robot", str(bad_bytes), "--n", "4", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert "latin1.toml" in err and "not UTF-8" in err and err.count("\n") == 1, err
    for i, (text, message) in enumerate(cases.items()):
        path = tmp_path / f"robot{i}.toml"
        path.write_text(text)
        out = tmp_path / f"o{i}"
        code = main(["sweep", "--robot", str(path), "--n", "4", "--out", str(out)])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1 and message in err, (text, err)
        assert not out.exists()
    assert main(["sweep", "--motor", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "m")]) == 2
    assert "cannot read motor file" in capsys.readouterr().err


def test_robot_file_keys_have_one_spelling_and_the_old_one_is_read_with_a_warning(tmp_path):
    import warnings

    from hoopjax import robot

    new = tmp_path / "new.toml"
    new.write_text("torque_limit = 3.0\ncontrol_rate = 100.0\nmodel = 'hoop'\n")
    old = tmp_path / "old.toml"
    old.write_text("torque-limit = 3.0\ncontrol-rate = 100.0\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        read_old = robot.load_robot(old)
    assert {str(w.message).split(": ", 1)[1] for w in caught} == {
        "write torque_limit for torque-limit (every key is spelled with underscores)",
        "write control_rate for control-rate (every key is spelled with underscores)",
    }
    read_new = robot.load_robot(new)
    assert (read_old.torque_limit, read_old.control_rate) == (read_new.torque_limit, read_new.control_rate)
    assert read_new.model == "hoop" and read_old.model is None


def test_bench_runs_the_example_robot_at_a_step_that_divides_its_period(capsys):
    from hoopjax.cli import main as cli_main

    assert cli_main(["bench", "--robot", str(ROBOT), "--n", "16", "--steps", "4", "--repeats", "1"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["dt"] == pytest.approx(0.005) and result["hardware"]["control_rate_hz"] == pytest.approx(
        200.0
    )
