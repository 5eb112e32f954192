"""The paper's gain conditions against an independent transcription of the formulas."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import hoopjax as hj
from hoopjax.cli import main
from hoopjax.conditions import bounds, default_constants, k2_bound


def reference_constants(p, kx=100.0):
    M = p.m_h + p.m_a
    i_max = p.I_h + M * p.r**2
    i_min = i_max - (p.m_a * p.r * p.l) ** 2 / (p.I_a + p.m_a * p.l**2)
    mu = 1 + (p.m_a * p.r * p.l) ** 2 * kx / (
        2
        * np.sqrt(
            (p.I_h + M * p.r**2)
            * ((p.I_h + M * p.r**2) * (p.I_a + p.m_a * p.l**2) - (p.m_a * p.r * p.l) ** 2)
        )
    )
    return 1 - i_min / i_max, mu, 1.5 / mu, p.r


def reference_bounds(kp, kd, ki, delta, mu, kappa, r):
    k1 = ki / (2 * kd) * (np.sqrt(1 + 16 * r * kappa**2 * kd**2 / ki) - 1)
    k2 = (
        r
        * ki**2
        / (2 * kd**4)
        * (1 + np.sqrt(1 + 4 * kd**3 * (ki**2 + 4 * kappa * kd**3 * (1 + kappa * kd**3)) / (r * ki**3)))
    )
    ki_max = kd**3 * (1 - delta**2) / mu
    kp_min = max(k1, k2, 2 * kappa * kd**2)
    return k1, k2, ki_max, kp_min, (0 < ki < ki_max) and (kp > kp_min)


def test_default_constants():
    for plant in (hj.pendulum(), hj.pendulum().scaled(1.3).replace(l=0.1)):
        c = default_constants(plant)
        np.testing.assert_allclose([float(x) for x in c], reference_constants(plant), rtol=1e-12)
    c = default_constants(hj.pendulum())
    assert float(c.mu) == pytest.approx(10.0005, abs=1e-4) and float(c.delta) == pytest.approx(
        0.430946, abs=1e-6
    )
    override = default_constants(hj.pendulum(), mu=4.0)
    assert float(override.kappa) == pytest.approx(1.5 / 4.0)


def test_bounds_match_the_printed_formulas():
    rng = np.random.default_rng(7)
    for _ in range(200):
        kd = rng.uniform(0.5, 20)
        ki = rng.uniform(0.01, 50)
        kp = rng.uniform(0.1, 200)
        consts = (rng.uniform(0, 0.9), rng.uniform(1, 20), rng.uniform(0.05, 1), rng.uniform(0.05, 1))
        c = hj.conditions.Constants(*(jnp.float64(x) for x in consts))
        ours = bounds(hj.Gains(kp, kd, ki), c)
        ref = reference_bounds(kp, kd, ki, *consts)
        np.testing.assert_allclose(
            [float(ours.k1), float(ours.k2), float(ours.ki_max), float(ours.kp_min)], ref[:4], rtol=1e-12
        )
        assert bool(ours.satisfied) == ref[4]


def test_paper_gains_and_edges():
    c = default_constants(hj.pendulum())
    assert bool(bounds(hj.Gains(16.0, 7.0, 4.0), c).satisfied)
    kp_min = float(bounds(hj.Gains(16.0, 7.0, 4.0), c).kp_min)
    assert not bool(bounds(hj.Gains(kp_min * 0.999, 7.0, 4.0), c).satisfied)
    ki_max = float(bounds(hj.Gains(16.0, 7.0, 4.0), c).ki_max)
    assert not bool(bounds(hj.Gains(1e4, 7.0, ki_max * 1.001), c).satisfied)
    assert not bool(bounds(hj.Gains(16.0, 7.0, -1.0), c).satisfied)


def test_conditions_cli_json(capsys):
    assert main(["conditions", "--gains", "16,7,4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"model", "constants", "k1", "k2", "ki_max", "kp_min", "satisfied"}
    assert set(out["constants"]) == {"delta", "mu", "kappa", "r"}
    ref = reference_bounds(16.0, 7.0, 4.0, *reference_constants(hj.pendulum()))
    assert out["kp_min"] == pytest.approx(ref[3], rel=1e-12) and out["satisfied"] is True
    assert out["constants"]["r"] == 0.18
    assert main(["conditions", "--gains", "16,7,4", "--mu", "20", "--kappa", "0.07", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["constants"]["mu"] == 20.0 and out["constants"]["kappa"] == 0.07
    # Gains that fail the conditions exit 1 (scripts can test them); the output is still given.
    assert main(["conditions", "--gains", "4,7,4", "--json"]) == 1
    assert json.loads(capsys.readouterr().out)["satisfied"] is False
    assert main(["conditions", "--gains", "4,7,4"]) == 1 and "FAILS" in capsys.readouterr().out


def test_conditions_judge_the_gains_on_a_robot_file(tmp_path, capsys):
    """The robot file's [plant] is the model the conditions are computed for (not the paper's)."""
    robot = tmp_path / "heavy.toml"
    robot.write_text("[plant]\nm_a = 6.0\nl = 0.16\n")
    assert main(["conditions", "--gains", "16,7,4", "--robot", str(robot), "--json"]) in (0, 1)
    out = json.loads(capsys.readouterr().out)
    assert out["model"]["m_a"] == 6.0 and out["model"]["l"] == 0.16 and out["model"]["robot_file"]
    ref = reference_bounds(16.0, 7.0, 4.0, *reference_constants(hj.pendulum().replace(m_a=6.0, l=0.16)))
    assert out["kp_min"] == pytest.approx(ref[3], rel=1e-12)
    assert main(["conditions", "--gains", "16,7,4", "--robot", str(tmp_path / "none.toml")]) == 2


def test_k2_in_its_stable_form_equals_the_printed_one_and_does_not_overflow():
    c = default_constants(hj.pendulum())
    with jax.enable_x64(True):
        rng = np.random.default_rng(4)
        for kd, ki in rng.uniform(0.1, 30.0, size=(200, 2)):
            printed = reference_bounds(16.0, kd, ki, *reference_constants(hj.pendulum()))[1]
            assert float(k2_bound(kd, ki, c)) == pytest.approx(printed, rel=1e-12)
        # The printed form overflows here (k_d^9 = 1e315); the bound itself is finite.
        assert np.isfinite(float(k2_bound(jnp.float64(1e35), jnp.float64(1.0), c)))


@pytest.mark.parametrize(
    "extra,message",
    [
        (["--gains", "1,2"], "3 comma-separated"),
        (["--gains", "16,7,4", "--delta", "1.5"], "--delta must be in [0, 1)"),
        (["--gains", "16,7,4", "--mu", "0"], "--mu must be positive"),
        (["--gains", "16,7,4", "--kx", "-1"], "--kx must be positive"),
        (["--gains", "16,7,4", "--r", "nan"], "--r must be finite"),
        (["--gains", "0,7,4"], "kp must be positive"),
        (["--gains", "16,-7,4"], "kd must be positive"),
        (["--gains", "16,7,1e300"], "overflow double precision"),
    ],
)
def test_conditions_cli_bad_input(capsys, extra, message):
    assert main(["conditions", *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


@pytest.mark.parametrize(
    "gains,message",
    [
        (hj.Gains(16.0, 0.0, 4.0), "kd must be positive"),
        (hj.Gains(16.0, -1.0, 4.0), "kd must be positive"),
        (hj.Gains(16.0, 7.0, float("nan")), "ki must be finite"),
        (hj.Gains(float("inf"), 7.0, 4.0), "kp must be finite"),
    ],
)
def test_bounds_refuse_gains_they_are_not_defined_for(gains, message):
    with pytest.raises(ValueError, match=message):
        bounds(gains, default_constants(hj.pendulum()))
