"""The public API: jit, vmap, grad, no recompilation, dtypes, failure isolation."""

import math
import os
import re
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import central_differences, without_a_device_count

import hoopjax as hj
from hoopjax._pytree import stack
from hoopjax.core import _rollout as rollout_module
from hoopjax.simulation import STATUS_NONFINITE, STATUS_OK, STATUS_SPEED, State, closed_loop, rollout

F64 = jnp.float64
X0 = State(*(jnp.asarray(v, F64) for v in hj.PAPER_INITIAL_STATE))


def system(kp=16.0, kd=7.0, ki=4.0, scale=1.5, beta_deg=20.0, reference=None):
    nominal = hj.pendulum()
    return jax.tree_util.tree_map(
        lambda x: jnp.asarray(x, F64),
        closed_loop(
            plant=nominal.scaled(scale),
            controller=hj.Controller(hj.Gains(kp, kd, ki), nominal),
            reference=reference or hj.fixed_point(),
            beta=np.radians(beta_deg),
        ),
    )


run_metrics = jax.jit(
    lambda s, dt, limit: rollout(s, X0, dt, n_steps=300, record=False, omega_a_limit=limit)[1]
)


def test_make_step_is_pure_jittable_and_compiles_once():
    nominal = hj.pendulum()
    step = jax.jit(
        hj.make_step(nominal.scaled(1.5), hj.Controller(hj.Gains(), nominal), hj.fixed_point(), 0.3, 1e-3)
    )
    s1 = step(X0, 0.0)
    s2 = step(s1, 1e-3)
    assert step._cache_size() == 1
    assert isinstance(s2, State) and float(s2.o) != float(X0.o)
    # Pure: the same input gives the same output.
    np.testing.assert_array_equal(np.asarray(step(X0, 0.0).omega_a), np.asarray(s1.omega_a))


def test_the_readme_step_loop_compiles_once():
    nominal = hj.pendulum()
    plant, controller = nominal.scaled(1.5), hj.Controller(hj.Gains(kp=16, kd=7, ki=4), nominal)
    beta = math.radians(20.0)  # a Python float: this suite runs with x64 on, where np.float64 would promote
    step = jax.jit(hj.make_step(plant, controller, hj.fixed_point(1.0), beta, dt=1e-3))
    state = hj.as_state(hj.PAPER_INITIAL_STATE, "float32")
    for k in range(5):
        state = step(state, k * 1e-3)
    assert step._cache_size() == 1 and state.o.dtype == jnp.float32
    # Python floats for the state (weak types) would be a second program:
    step(hj.PAPER_INITIAL_STATE, 0.0)
    assert step._cache_size() == 2


def test_make_step_vmaps_over_gains_and_differentiates():
    nominal = hj.pendulum()

    def one_step(kp):
        controller = hj.Controller(hj.Gains(kp, 7.0, 4.0), nominal)
        return hj.make_step(nominal, controller, hj.fixed_point(), 0.0, 1e-2)(X0, 0.0).omega

    kps = jnp.array([8.0, 16.0, 32.0], F64)
    batched = jax.vmap(one_step)(kps)
    looped = jnp.stack([one_step(k) for k in kps])
    np.testing.assert_allclose(batched, looped, rtol=1e-14)
    h = 1e-5
    fd = (one_step(16.0 + h) - one_step(16.0 - h)) / (2 * h)
    assert float(jax.grad(one_step)(16.0)) == pytest.approx(float(fd), rel=1e-7)


def test_vmap_equals_python_loop():
    betas = np.radians([-20.0, -5.0, 0.0, 10.0, 20.0])
    scales = np.array([0.6, 0.9, 1.0, 1.2, 1.5])
    batch = stack([system(scale=s, beta_deg=np.degrees(b)) for s, b in zip(scales, betas, strict=True)])
    batched = jax.vmap(run_metrics, in_axes=(0, None, None))(batch, 0.01, 100.0)
    for i, (s, b) in enumerate(zip(scales, betas, strict=True)):
        single = run_metrics(system(scale=s, beta_deg=np.degrees(b)), 0.01, 100.0)
        for name, value in single.arrays().items():
            np.testing.assert_allclose(getattr(batched, name)[i], value, rtol=1e-12, err_msg=name)
    # The same batch named by its leaves: no stacking by hand, no in_axes tree for the loop.
    nominal = hj.pendulum()
    named = {
        "plant.beta": betas,
        **{f"plant.params.{k}": getattr(nominal, k) * scales for k in ("m_h", "I_h", "m_a", "I_a")},
    }
    by_name = jax.vmap(run_metrics, in_axes=(0, None, None))(hj.utils.batch(system(), named), 0.01, 100.0)
    for name, value in batched.arrays().items():
        np.testing.assert_array_equal(getattr(by_name, name), value, err_msg=name)
    for bad, message in (
        (
            {"plant.params.mass": betas},
            "plant.params.mass: plant.params has no field 'mass'; it has m_h, I_h",
        ),
        ({"plant.params": betas}, "plant.params is not a leaf"),
        ({"beta": betas}, "beta: ClosedLoop has no field 'beta'; it has plant, controller"),
        ({"plant.beta": betas, "plant.params.m_h": betas[:2]}, "the same leading length"),
        ({}, "at least one path"),
    ):
        with pytest.raises(ValueError, match=re.escape(message)):
            hj.utils.batch(system(), bad)


def test_integer_gains_are_refused_by_grad_with_the_reason_and_vmap_axes_stay_integers():
    """jax.grad needs floating inputs: Gains(16, 7, 4) is refused with JAX's reason (use floats);
    the integers of an in_axes tree of Gains are left alone, so vmap over one gain works."""
    nominal = hj.pendulum()

    def speed(gains):
        return hj.make_step(nominal, hj.Controller(gains, nominal), hj.fixed_point(), 0.0, 1e-2)(
            X0, 0.0
        ).omega

    with pytest.raises(TypeError, match="real- or complex-valued inputs"):
        jax.grad(speed)(hj.Gains(16, 7, 4))
    assert float(jax.grad(speed)(hj.Gains(16.0, 7.0, 4.0)).kp) != 0.0
    kps = jnp.array([8.0, 16.0], F64)
    batch = hj.Gains(kp=kps, kd=7.0, ki=4.0)
    speeds = jax.vmap(speed, in_axes=(hj.Gains(kp=0, kd=None, ki=None),))(batch)
    np.testing.assert_allclose(speeds, [speed(hj.Gains(float(k), 7.0, 4.0)) for k in kps], rtol=1e-12)


def test_use_cpu_cores_splits_the_cpu_before_jax_starts():
    script = (
        "import warnings, hoopjax as hj; hj.utils.use_cpu_cores(2); import jax; n = jax.device_count()\n"
        "with warnings.catch_warnings(record=True) as w:\n"
        "    warnings.simplefilter('always'); hj.utils.use_cpu_cores(3)\n"
        "print(n, 'already started with 2' in str(w[0].message))"
    )
    env = without_a_device_count(dict(os.environ))
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env)
    assert proc.stdout.split() == ["2", "True"], proc.stderr


def test_simulate_does_not_recompile_for_new_values():
    nominal = hj.pendulum()
    ref = hj.fixed_point()
    kwargs = dict(T=0.5, dt=0.01, dtype="float64")
    hj.simulate(nominal, hj.Controller(hj.Gains(), nominal), ref, 0.1, **kwargs)
    before = rollout_module._rollout_jit._cache_size()
    tr = hj.simulate(
        nominal.scaled(1.3),
        hj.Controller(hj.Gains(10.0, 5.0, 1.0), nominal),
        ref,
        -0.2,
        X0._replace(o=0.5),
        **kwargs,
    )
    assert rollout_module._rollout_jit._cache_size() == before
    assert tr.t.shape == (51,) and float(tr.t[0]) == 0.0 and float(tr.t[-1]) == pytest.approx(0.5)


def test_float32_by_default_and_float64_on_request():
    nominal = hj.pendulum()
    args = (nominal, hj.Controller(hj.Gains(), nominal), hj.fixed_point(), 0.0)
    assert hj.simulate(*args, T=0.05, dt=0.01).states.o.dtype == jnp.float32
    assert hj.simulate(*args, T=0.05, dt=0.01, dtype="float64").states.o.dtype == jnp.float64
    with pytest.raises(ValueError, match="float32 or float64"):
        hj.simulate(*args, T=0.05, dt=0.01, dtype="int32")


def simulate(**options):
    return hj.simulate(hj.pendulum(), hj.Controller(), hj.fixed_point(), T=0.1, **options)


@pytest.mark.parametrize(
    "call,message",
    [
        (lambda: rollout(system(), X0, 0.01, n_steps=-5), "n_steps must be a whole number of steps"),
        (lambda: rollout(system(), X0, -0.01, n_steps=5), "dt must be positive"),
        (lambda: simulate(omega_a_limit=float("nan")), "omega_a_limit must be positive"),
        (lambda: simulate(error_limit=0.0), "error_limit must be positive"),
        (lambda: rollout(system().__class__(hj.pendulum(), hj.Controller(), hj.fixed_point()), X0, 0.01, 5),
         "plant must implement hoopjax.core.AbstractPlant"),
    ],
)  # fmt: skip
def test_bad_rollout_arguments_are_refused_before_any_work(call, message):
    """Each bad argument is a ValueError naming it, before anything runs."""
    with pytest.raises(ValueError, match=re.escape(message)):
        call()


def test_gradient_of_rollout_cost_matches_finite_differences():
    def cost(gains):
        s = system(*gains, scale=1.5, beta_deg=20.0, reference=hj.sinusoidal())
        return rollout(s, X0, 0.01, n_steps=300, record=False)[1].ise

    gains = jnp.array([16.0, 7.0, 4.0], F64)
    grad = np.asarray(jax.jit(jax.jacfwd(cost))(gains))  # reverse mode: tests/test_tuning.py
    fd = central_differences(cost, gains)
    np.testing.assert_allclose(grad, fd, rtol=1e-6)
    assert np.all(np.abs(grad) > 1e-6)


def test_failed_rollouts_are_frozen_and_isolated():
    """One rollout beyond the equilibrium incline, one with a NaN gain, one whose hoop rolls away
    down the slope with a slow actuator: none touches the others, and each has its status."""
    members = [
        system(),
        system(beta_deg=60.0),  # above the 36 deg limit: the hoop cannot be held, omega_a runs away
        system(kd=float("nan")),
        system(scale=1.0),
        system(kp=0.5, kd=0.5, ki=0.05, scale=1.0, beta_deg=25.0),  # |omega_a| stays near 50 rad/s
    ]
    batch = stack(members)
    limit = 100.0
    batched = jax.vmap(lambda s: rollout(s, X0, 0.01, n_steps=1500, record=True, omega_a_limit=limit))(batch)
    trajectory, metrics = batched
    assert list(np.asarray(metrics.status)) == [STATUS_OK, STATUS_SPEED, STATUS_NONFINITE, STATUS_OK,
                                                hj.Status.LOST_TRACK]  # fmt: skip
    # Lost track at the first sample whose error exceeds the 10 m bound, and frozen there.
    error = np.abs(np.asarray(trajectory.states.o[4]) - np.asarray(trajectory.o_ref[4]))
    first = int(np.argmax(error > rollout_module.DEFAULT_ERROR_LIMIT))
    assert error[first - 1] <= 10.0 < error[first] and float(metrics.failure_time[4]) == pytest.approx(
        first * 0.01
    )
    np.testing.assert_array_equal(
        np.asarray(trajectory.states.o[4, first:]), float(trajectory.states.o[4, first])
    )
    assert hj.Status.LOST_TRACK.message.startswith("lost track")
    for leaf in jax.tree_util.tree_leaves(trajectory.states):
        assert np.all(np.isfinite(np.asarray(leaf)))
    assert np.all(np.abs(np.asarray(trajectory.states.omega_a)) <= limit)
    # Frozen: after the failure time the diverged rollout's state does not move.
    i_fail = math.ceil(float(metrics.failure_time[1]) / 0.01 - 1e-9)  # crossing inside a step
    assert 0 < i_fail < 1500
    np.testing.assert_array_equal(
        np.asarray(trajectory.states.o[1, i_fail:]), float(trajectory.states.o[1, -1])
    )
    for i in (0, 3):
        single = rollout(members[i], X0, 0.01, n_steps=1500, record=False, omega_a_limit=limit)[1]
        np.testing.assert_allclose(metrics.ise[i], single.ise, rtol=1e-12)


def _misuses():
    import jax.numpy as jnp

    from hoopjax._pytree import cast_floats
    from hoopjax.conditions import default_constants
    from hoopjax.control import Controller, Gains, custom, fixed_point
    from hoopjax.model import pendulum
    from hoopjax.simulation import Hardware, closed_loop, rollout, sampled, simulate
    from hoopjax.sweeps import box, sweep

    p = pendulum()
    pid = Controller(Gains(), p)
    short = dict(T=0.1, dt=0.01)
    loop = closed_loop(p, pid, fixed_point())
    x0 = hj.as_state(hj.PAPER_INITIAL_STATE)
    return {
        "array leaf without vmap": (
            lambda: simulate(closed_loop(p, pid, fixed_point(), jnp.array([0.1, 0.2])), **short),
            "system.plant.beta (2,) need jax.vmap",
        ),
        "gains as strings": (
            lambda: simulate(p, Controller(Gains(kp="16"), p), fixed_point(), **short),
            "kp must be a number or an array, got the str '16'",
        ),
        "gains as a list": (
            lambda: simulate(p, Controller(Gains(kp=[16, 1]), p), fixed_point(), **short),
            "kp must be a number or an array, got the list",
        ),
        "x0 as a dict": (lambda: simulate(p, pid, fixed_point(), x0={"o": 1.0}, **short), "got dict"),
        "x0 as strings": (
            lambda: simulate(p, pid, fixed_point(), x0=tuple("abcde"), **short),
            "x0.o must be a number",
        ),
        "x0 NaN": (
            lambda: simulate(p, pid, fixed_point(), x0=(np.nan, 0, 0, 0, 0), **short),
            "x0.o must be finite",
        ),
        "nominal None": (
            lambda: simulate(p, Controller(Gains(), None), fixed_point(), **short),
            "nominal plant must be hoopjax.PlantParams, got NoneType",
        ),
        "vector reference": (
            lambda: simulate(p, pid, custom(lambda t: jnp.array([t, t])), **short),
            "reference of shape (), but the reference gives (2,)",
        ),
        "float16 simulate": (
            lambda: simulate(p, pid, fixed_point(), dtype="float16", **short),
            "float32 or float64",
        ),
        "float16 sweep": (
            lambda: sweep(box(), n=4, dtype="float16", progress=False, **short),
            "float32 or float64",
        ),
        "timing built for another dt": (
            lambda: simulate(p, pid, fixed_point(), hardware=Hardware(timing=sampled(100, 1e-3)), **short),
            "built for dt = 0.001 s",
        ),
        "cast to int32": (lambda: cast_floats(p, "int32"), "floating dtype"),
        "kx negative": (lambda: default_constants(p, kx=-1), "kx must be positive"),
        "delta above 1": (lambda: default_constants(p, delta=2), "delta must be in [0, 1)"),
        "NaN plant in the constants": (
            lambda: default_constants(p.replace(m_h=np.nan)),
            "m_h must be finite",
        ),
        "zero rollouts": (lambda: sweep(box(), n=0, progress=False, **short), "n must be a positive integer"),
        "NaN speed bound": (
            lambda: simulate(p, pid, fixed_point(), omega_a_limit=np.nan, **short),
            "omega_a_limit must be positive",
        ),
        "negative step count": (lambda: rollout(loop, x0, 0.01, -5), "n_steps must be a whole number"),
        "negative step": (lambda: rollout(loop, x0, -0.01, 5), "dt must be positive"),
    }


def test_every_api_misuse_is_a_value_error_naming_its_argument():
    """Once JAX-internal messages, or silently wrong (float16 counted 30001 samples with 5876
    distinct times; a 100 Hz timing at dt = 10 ms ran at 10 Hz)."""
    for name, (call, message) in _misuses().items():
        with pytest.raises(ValueError) as info:
            call()
        assert message in str(info.value), (name, str(info.value))


def test_rollout_tail_metrics_default_to_the_last_five_seconds():
    """rollout's tail window defaulted to the whole run, so its tail_max_abs_error was the
    initial error (3 m here); it is the last DEFAULT_TAIL_WINDOW seconds, as in simulate."""
    from hoopjax.core import DEFAULT_TAIL_WINDOW

    nominal = hj.pendulum()
    loop = closed_loop(nominal, hj.Controller(hj.Gains(), nominal), hj.fixed_point())
    x0 = hj.as_state(hj.PAPER_INITIAL_STATE)
    run = jax.jit(rollout, static_argnames=("n_steps", "record"))
    _, default = run(loop, x0, 0.01, n_steps=3000, record=False)
    _, last = run(loop, x0, 0.01, n_steps=3000, record=False, tail_start=30.0 - DEFAULT_TAIL_WINDOW)
    _, whole = run(loop, x0, 0.01, n_steps=3000, record=False, tail_start=0.0)
    assert float(default.tail_max_abs_error) == float(last.tail_max_abs_error) < 0.05
    assert float(whole.tail_max_abs_error) == pytest.approx(3.0)
