"""Gain tuning: feasibility by construction, gradients, finiteness under divergence, resume."""

import json
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hoopjax as hj
from hoopjax.cli import main
from hoopjax.conditions import bounds, default_constants
from hoopjax.sweeps import Grid
from tuning.feasible import FeasibleGains
from tuning.objective import Objective, draw_batch, loss, loss_and_grad
from tuning.optimize import TuneConfig, tune

CONSTANTS = default_constants(hj.pendulum())
PARAM = FeasibleGains(CONSTANTS)
to_gains = jax.jit(PARAM.__call__)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-30, 30), min_size=3, max_size=3))
def test_every_unconstrained_point_maps_to_feasible_gains(u):
    g = to_gains(jnp.asarray(u, jnp.float64))
    b = bounds(g, CONSTANTS)
    assert bool(b.satisfied)
    # with the margin: strictly inside, not on the boundary
    assert float(g.ki) <= (1 - PARAM.margin) * float(b.ki_max) * (1 + 1e-9)
    assert float(g.kp) >= (1 + PARAM.margin) * float(b.kp_min) * (1 - 1e-9)


def test_inverse_round_trip_and_outside_points():
    for gains in (hj.Gains(4.0, 2.0, 0.5), hj.Gains(16.0, 7.0, 4.0)):
        back = PARAM(PARAM.inverse(gains))
        np.testing.assert_allclose(
            [float(back.kp), float(back.kd), float(back.ki)], [gains.kp, gains.kd, gains.ki], rtol=1e-9
        )
    with pytest.raises(ValueError, match="outside the tuning region"):
        PARAM.inverse(hj.Gains(10.0, 7.0, 4.0))  # kp below the (kpCond) bound


def small_problem(betas=(0.1, -0.2), T=1.0, dtype="float64"):
    grid = Grid(factors={"m_a": (0.9, 1.2)}, beta=betas)
    batch = draw_batch(grid, grid.size, seed=0, dtype=dtype)
    objective = Objective(parametrization=PARAM, nominal=hj.pendulum(), T=T, dt=0.01)
    return objective, batch


def test_forward_and_reverse_gradients_agree_and_match_finite_differences():
    objective, batch = small_problem()
    u = PARAM.inverse(hj.Gains(16.0, 7.0, 4.0)).astype(jnp.float64)
    value_f, grad_f = jax.jit(lambda v: loss_and_grad(objective, v, batch, "forward"))(u)
    value_r, grad_r = jax.jit(lambda v: loss_and_grad(objective, v, batch, "reverse"))(u)
    assert float(value_f) == pytest.approx(float(value_r), rel=1e-12)
    np.testing.assert_allclose(grad_f, grad_r, rtol=1e-6)
    f = jax.jit(lambda v: loss(objective, v, batch))
    h = 1e-5
    fd = [(float(f(u.at[i].add(h))) - float(f(u.at[i].add(-h)))) / (2 * h) for i in range(3)]
    np.testing.assert_allclose(grad_f, fd, rtol=1e-5, atol=1e-9)
    assert np.all(np.abs(np.asarray(grad_f)) > 1e-6)


def test_diverging_rollouts_give_finite_gradients():
    """Beyond the 36.6 deg limit the actuator runs away; the gradient stays finite in both modes."""
    objective, batch = small_problem(betas=(0.1, np.radians(60.0)), T=1.5, dtype="float32")
    u = PARAM.inverse(hj.Gains(16.0, 7.0, 4.0)).astype(jnp.float32)
    from tuning.objective import per_rollout_cost

    _, diverged = jax.jit(lambda v: per_rollout_cost(objective, v, batch))(u)
    assert int(jnp.sum(diverged)) == 2  # both 60 deg members diverge
    for mode in ("forward", "reverse"):
        # The plain mean gradient, no clipping or masking: finite because rollouts freeze first.
        value, grad = jax.jit(lambda v, mode=mode: loss_and_grad(objective, v, batch, mode))(u)
        assert np.isfinite(float(value)) and np.all(np.isfinite(np.asarray(grad))), mode
        assert np.any(np.asarray(grad) != 0.0)


def test_a_diverged_rollout_is_differentiable_through_its_crossing_time():
    """Its cost falls as the speed bound is crossed later; that gradient matches central differences."""
    objective, batch = small_problem(betas=(np.radians(60.0),), T=1.5)
    u = PARAM.inverse(hj.Gains(16.0, 7.0, 4.0)).astype(jnp.float64)
    from tuning.objective import per_rollout_cost

    assert bool(jax.jit(lambda v: per_rollout_cost(objective, v, batch))(u)[1].all())
    _, grad = jax.jit(lambda v: loss_and_grad(objective, v, batch, "forward"))(u)
    f = jax.jit(lambda v: loss(objective, v, batch))
    h = 1e-8  # the interpolated crossing time has kinks at step boundaries: stay inside one step
    fd = [(float(f(u.at[i].add(h))) - float(f(u.at[i].add(-h)))) / (2 * h) for i in range(3)]
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-9)
    assert np.all(np.abs(np.asarray(grad)) > 1e-6)


TINY = dict(iters=4, n_train=4, n_val=64, T_train=1.0, dt_train=0.01, validate_every=2, checkpoint_every=1)


def test_resume_reaches_the_same_gains(tmp_path):
    config = TuneConfig(**TINY)
    full = tune(config, out_dir=tmp_path / "full", progress=False)
    part = tune(config, out_dir=tmp_path / "part", progress=False, stop_after=2)
    assert len(part.history) == 2
    resumed = tune(config, out_dir=tmp_path / "part", resume=True, progress=False)
    assert [h["loss"] for h in resumed.history] == [h["loss"] for h in full.history]
    for key in ("kp", "kd", "ki"):
        assert getattr(resumed.gains, key) == getattr(full.gains, key)
    assert (
        resumed.report["satisfied"] and full.report["val_success_rate"] == resumed.report["val_success_rate"]
    )
    # Patience: with none to spare, the run stops one iteration after its best and says so;
    # resuming that stopped run does nothing more.
    eager = TuneConfig(**{**TINY, "iters": 6, "learning_rate": 1.0, "patience": 1})  # overshoots at once
    stopped = tune(eager, out_dir=tmp_path / "stop", progress=False)
    best = stopped.report["best_iteration"]
    assert stopped.report["stopped_early"] and len(stopped.history) == best + 2
    again = tune(eager, out_dir=tmp_path / "stop", resume=True, progress=False)
    assert len(again.history) == len(stopped.history)
    with pytest.raises(ValueError, match="other settings"):
        tune(TuneConfig(**{**TINY, "seed": 1}), out_dir=tmp_path / "part", resume=True, progress=False)


def test_tune_cli_writes_outputs(tmp_path, capsys):
    argv = ["tune", "--iters", "2", "--n-train", "4", "--n-val", "64", "--T-train", "1", "--dt-train", "0.01"]
    argv += ["--torque-limit", "30", "--control-rate", "50", "--noise", "theta_a=0.002"]  # tuned for a robot
    assert main([*argv, "--validate-every", "1", "--no-progress", "--out", str(tmp_path)]) == 0
    gains = json.loads((tmp_path / "gains.json").read_text())
    hardware = gains["problem"]["hardware"]
    assert hardware["control_rate_hz"] == 50.0 and hardware["actuator"]["torque_limit"] == 30.0
    for key in ("kp", "kd", "ki", "constants", "satisfied", "val_success_rate", "val_mean_capped_ise"):
        assert key in gains
    assert gains["satisfied"] is True
    history = json.loads((tmp_path / "history.json").read_text())
    assert len(history) == 2 and {"loss", "kp", "grad_norm", "wall_time_s"} <= set(history[0])
    assert "val_success_rate" in history[-1]
    assert (tmp_path / "tuning.png").stat().st_size > 10_000
    # The same run with the training batch split over two devices: the same losses.
    two = tmp_path / "two"
    options = ["--validate-every", "1", "--no-progress", "--cpu-devices", "2", "--out", str(two)]
    proc = subprocess.run(
        [sys.executable, "-m", "hoopjax", *argv, *options],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads((two / "gains.json").read_text())["devices"] == 2
    sharded = json.loads((two / "history.json").read_text())
    np.testing.assert_allclose([h["loss"] for h in sharded], [h["loss"] for h in history], rtol=1e-5)
    capsys.readouterr()
    assert (
        main(["tune", "--init", "10,7,4", "--iters", "1", "--no-progress", "--out", str(tmp_path / "x")]) == 2
    )
    assert "outside the tuning region" in capsys.readouterr().err
    assert main(["tune", "--resume", "--no-progress", "--out", str(tmp_path / "none")]) == 2
    capsys.readouterr()
    assert main([*argv, "--no-progress", "--out", str(tmp_path)]) == 2  # a finished run is kept
    assert "holds a tuning run" in capsys.readouterr().err
    other_robot = [a if a != "30" else "20" for a in argv]
    assert (
        main([*other_robot, "--validate-every", "1", "--no-progress", "--resume", "--out", str(tmp_path)])
        == 2
    )
    assert "another robot" in capsys.readouterr().err


def test_derivative_free_baselines_minimize_a_quadratic():
    from tuning.search import cma_es, random_search

    target = np.array([1.0, -2.0, 0.5])
    f = lambda u: float(np.sum((np.asarray(u) - target) ** 2))  # noqa: E731
    *_, (n, best_u, best) = random_search(f, np.zeros(3), evaluations=400, scale=2.0, report_every=100)
    assert n == 400 and best < f(np.zeros(3)) * 0.2 and best == pytest.approx(f(best_u))
    pytest.importorskip("cma")
    *_, (n, best_u, best) = cma_es(f, np.zeros(3), evaluations=400)
    assert n >= 400 - 8 and best < 1e-6 and np.allclose(best_u, target, atol=1e-3)


def test_feasible_gains_compare_every_field_and_configs_reject_bad_values():
    c = default_constants(hj.pendulum())
    assert FeasibleGains(c) == FeasibleGains(c) and hash(FeasibleGains(c)) == hash(FeasibleGains(c))
    assert FeasibleGains(c) != FeasibleGains(c, smoothing=0.05)  # a different map, a different cache key
    assert hash(FeasibleGains(c)) != hash(FeasibleGains(c, smoothing=0.05))
    for bad, message in (
        ({"tail_weight": float("nan")}, "tail_weight must be non-negative and finite"),
        ({"init": (4.0, 2.0)}, "three positive finite gains"),
        ({"init": (4.0, 2.0, float("inf"))}, "three positive finite gains"),
    ):
        with pytest.raises(ValueError, match=message):
            TuneConfig(**bad).validate()
