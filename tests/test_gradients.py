"""Training gradients: exact ones agree across modes and with finite differences and stay finite
through divergence; the windowed sensitivity equals a chunked computation, and the smoothed
estimate equals its first-order expansion through the exact per-rollout gradients."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import hoopjax as hj
from hoopjax.conditions import default_constants
from hoopjax.control import fixed_point
from hoopjax.simulation import closed_loop, rollout
from hoopjax.sweeps import Grid
from tuning.config import TuneConfig
from tuning.feasible import FeasibleGains
from tuning.gradients import GradientEstimator, estimator_for, smoothed_gradient
from tuning.objective import (
    Objective,
    draw_batch,
    loss,
    loss_and_grad,
    per_rollout_cost,
    per_rollout_jacobian,
    window_steps,
)

PARAM = FeasibleGains(default_constants(hj.pendulum()))
DT, WINDOW, WINDOWS = 0.01, 25, 4  # four windows of a quarter second


def small_problem(betas=(0.1, -0.2), T=1.0, dtype="float64"):
    grid = Grid(factors={"m_a": (0.9, 1.2)}, beta=betas)
    batch = draw_batch(grid, grid.size, seed=0, dtype=dtype)
    objective = Objective(parametrization=PARAM, nominal=hj.pendulum(), T=T, dt=0.01)
    return objective, batch


def test_forward_and_reverse_gradients_agree_and_match_finite_differences():
    """They agree and match central differences; with a rollout beyond the 36.6 deg limit in the
    batch (it diverges) they still agree and stay finite. One compile per mode for both batches."""
    objective, batch = small_problem()
    _, diverging = small_problem(betas=(0.1, np.radians(60.0)))
    u = PARAM.inverse(hj.Gains(16.0, 7.0, 4.0)).astype(jnp.float64)
    forward = jax.jit(lambda v, b: loss_and_grad(objective, v, b, "forward"))
    reverse = jax.jit(lambda v, b: loss_and_grad(objective, v, b, "reverse"))
    for b in (batch, diverging):
        (value_f, grad_f), (value_r, grad_r) = forward(u, b), reverse(u, b)
        assert float(value_f) == pytest.approx(float(value_r), rel=1e-12)
        np.testing.assert_allclose(grad_f, grad_r, rtol=1e-6)
        assert np.all(np.isfinite(np.asarray(grad_r))) and np.all(np.abs(np.asarray(grad_f)) > 1e-6)
    diverged_value = value_f  # the loop's last batch is the diverging one
    value_f, grad_f = forward(u, batch)

    def f(v, b):  # the loss, as the forward program computes it (one program for values and slopes)
        return forward(v, b)[0]

    h = 1e-5
    fd = [(float(f(u.at[i].add(h), batch)) - float(f(u.at[i].add(-h), batch))) / (2 * h) for i in range(3)]
    np.testing.assert_allclose(grad_f, fd, rtol=1e-5, atol=1e-9)
    assert float(diverged_value) > float(value_f) + 10  # the diverged half pays the failure cost


def test_diverging_rollouts_give_finite_gradients():
    """Beyond the 36.6 deg limit the actuator runs away; the gradient stays finite in both modes."""
    objective, batch = small_problem(betas=(0.1, np.radians(60.0)), T=1.5, dtype="float32")
    _, calm = small_problem(betas=(0.1, 0.2), T=1.5, dtype="float32")
    u = PARAM.inverse(hj.Gains(16.0, 7.0, 4.0)).astype(jnp.float32)
    # The plain mean gradient, no clipping or masking: finite in float32 because rollouts freeze
    # first (reverse mode through divergence: the float64 agreement test above).
    forward = jax.jit(lambda v, b: loss_and_grad(objective, v, b, "forward"))
    value, grad = forward(u, batch)
    assert np.isfinite(float(value)) and np.all(np.isfinite(np.asarray(grad)))
    assert np.any(np.asarray(grad) != 0.0)
    assert float(value) > float(forward(u, calm)[0]) + 10  # the 60 deg pair diverged and pays for it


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


def _system(gains, beta=0.15):
    plant = hj.pendulum().replace(m_a=1.2)  # a model error, so the integrator works
    controller = hj.Controller(gains=gains, nominal=hj.pendulum())
    return closed_loop(plant=plant, controller=controller, reference=fixed_point(0.0), beta=beta)


def _sensitivity(n_steps, window):
    def value(k, x0, end_weight):
        t, m = rollout(_system(hj.Gains(*k)), x0, DT, n_steps, gradient_window=window)
        speed = m.actuator_speed_integral - end_weight * DT * t.states.omega_a[-1] ** 2
        return speed, speed

    return jax.jit(jax.jacfwd(value, has_aux=True))


def test_windowed_sensitivity_is_the_sum_of_each_windows_own():
    """d/dk of dt sum omega_a^2 with the sensitivity cut every W steps equals the sum, over the
    windows, of the derivative of each window's own terms from its recorded starting state held
    fixed (float64; the cut sample at a window's start carries no derivative in either)."""
    gains = jax.tree_util.tree_map(jnp.float64, hj.Gains(16.0, 7.0, 4.0))
    x0 = jax.tree_util.tree_map(jnp.float64, hj.PAPER_INITIAL_STATE)
    n = WINDOW * WINDOWS
    k0 = jnp.asarray([gains.kp, gains.kd, gains.ki])
    windowed, value_windowed = _sensitivity(n, WINDOW)(k0, x0, 0.0)
    full, value = _sensitivity(n, 0)(k0, x0, 0.0)
    traj, _ = rollout(_system(gains), x0, DT, n)
    one_window = _sensitivity(WINDOW, 0)
    chunked = 0.0
    for w in range(WINDOWS):
        start = jax.tree_util.tree_map(lambda x, w=w: x[w * WINDOW], traj.loop)
        # A window's end is the next window's (cut) start, except for the last window's.
        chunked = chunked + one_window(k0, start, 0.0 if w == WINDOWS - 1 else 1.0)[0]
    np.testing.assert_allclose(windowed, chunked, rtol=1e-9)
    assert float(value_windowed) == float(value)  # values unchanged
    assert np.max(np.abs(np.asarray(windowed - full))) > 1e-3 * np.max(np.abs(np.asarray(full)))


def test_smoothed_gradient_is_its_first_order_expansion_and_estimators_are_checked():
    """The antithetic estimate is, rollout by rollout, (J_i(u + s e_i) - J_i(u - s e_i)) / 2s e_i
    (each J_i evaluated here on its own), and tends for small s to (1/n) sum e_i e_i^T grad J_i
    through the exact per-rollout gradients and the same draws. The windowed estimate is the same
    in both autodiff modes through the training cost; with no clipping the clipped one is the exact
    mean gradient; bad settings are refused."""
    objective, batch = small_problem()
    u = PARAM.inverse(hj.Gains(16.0, 7.0, 4.0)).astype(jnp.float64)
    key = jax.random.key(3)

    @jax.jit
    def estimates(v, sigma):
        smoothed = smoothed_gradient(objective, v, batch, key, sigma)
        windowed = [GradientEstimator("windowed", m, 1e9, 0.25)(objective, v, batch, key).grad
                    for m in ("forward", "reverse")]  # fmt: skip
        clipped = GradientEstimator("clipped", clip_factor=1e9)(objective, v, batch, key).grad
        return smoothed, per_rollout_jacobian(objective, v, batch), windowed, clipped

    (smoothed, (cost, jac), windowed, clipped), (coarse, *_) = (estimates(u, s) for s in (1e-5, 0.2))
    eps = jax.random.normal(key, (batch.size, 3), jnp.float64)
    expected = jnp.mean(eps * jnp.sum(eps * jac, axis=1, keepdims=True), axis=0)
    np.testing.assert_allclose(smoothed.grad, expected, rtol=1e-5)
    assert float(smoothed.loss) == pytest.approx(float(jnp.mean(cost)), rel=1e-12)
    costs = jax.jit(lambda v: per_rollout_cost(objective, v, batch)[0])
    slopes = [(costs(u + 0.2 * e)[i] - costs(u - 0.2 * e)[i]) / 0.4 for i, e in enumerate(eps)]
    np.testing.assert_allclose(coarse.grad, jnp.mean(jnp.stack(slopes)[:, None] * eps, axis=0), rtol=1e-9)
    assert not np.allclose(coarse.grad, expected, rtol=1e-2)  # a sigma that smooths
    np.testing.assert_allclose(windowed[0], windowed[1], rtol=1e-6)
    assert not np.allclose(windowed[0], clipped, rtol=1e-3)
    np.testing.assert_allclose(clipped, jnp.mean(jac, axis=0), rtol=1e-12)
    # The windowed estimator cuts its objective's sensitivity every round(window / dt) steps.
    assert window_steps(dataclasses.replace(objective, gradient_window=0.25)) == 25
    assert window_steps(dataclasses.replace(objective, gradient_window=1e-9)) == 1
    assert window_steps(objective) == 0
    assert estimator_for(TuneConfig(gradient="smoothed", sigma=0.3)).sigma == 0.3
    with pytest.raises(ValueError, match="gradient must be one of clipped, windowed, smoothed"):
        TuneConfig(gradient="adjoint").validate()
    with pytest.raises(ValueError, match="window must be positive"):
        TuneConfig(window=0.0).validate()
    with pytest.raises(ValueError, match="sigma must be positive"):
        TuneConfig(sigma=float("nan")).validate()
    with pytest.raises(ValueError, match="sigma must be positive"):
        GradientEstimator("smoothed", sigma=0.0)
    with pytest.raises(ValueError, match="window must be at least dt_train"):
        TuneConfig(gradient="windowed", window=50.0).validate()
    with pytest.raises(ValueError, match="gradient_window must be a non-negative whole number"):
        rollout(_system(hj.Gains()), hj.PAPER_INITIAL_STATE, DT, 4, gradient_window=2.5)
