"""The float32 polynomial sine/cosine against float64 library values."""

import jax
import jax.numpy as jnp
import numpy as np

from hoopjax.model import dynamics, trig


def test_float32_sincos_accuracy():
    x = np.linspace(-8192.0, 8192.0, 400_001).astype(np.float32)
    x = np.concatenate([x, np.float32([0.0, np.pi / 4, np.pi / 2, np.pi, -np.pi / 2, 1e-20])])
    s, c = trig.sincos(jnp.asarray(x))
    assert s.dtype == jnp.float32 and c.dtype == jnp.float32
    exact = x.astype(np.float64)
    assert np.abs(np.asarray(s, np.float64) - np.sin(exact)).max() < 2 * 2.0**-24
    assert np.abs(np.asarray(c, np.float64) - np.cos(exact)).max() < 2 * 2.0**-24


def test_derivatives_are_exact_and_float64_uses_library():
    x = jnp.float32(0.7)
    assert float(jax.grad(trig.sin)(x)) == float(trig.cos(x))
    assert float(jax.grad(trig.cos)(x)) == -float(trig.sin(x))
    assert float(jax.grad(jax.grad(trig.sin))(x)) == -float(trig.sin(x))
    y = jnp.float64(0.7)
    assert float(trig.sin(y)) == float(jnp.sin(y)) and float(trig.cos(y)) == float(jnp.cos(y))


def test_float32_dynamics_match_float64():
    import hoopjax as hj

    plant = hj.pendulum().scaled(1.3)
    rng = np.random.default_rng(4)
    args = rng.normal(size=(100, 4)) * np.array([3.0, 20.0, 10.0, 0.5])
    for theta_a, omega_a, tau, beta in args:
        lo = dynamics.accelerations(
            jax.tree_util.tree_map(np.float32, plant), np.float32(beta), *np.float32([theta_a, omega_a, tau])
        )
        hi = dynamics.accelerations(plant, beta, theta_a, omega_a, tau)
        for a, b in zip(lo, hi, strict=True):
            assert a.dtype == jnp.float32
            assert abs(float(a) - float(b)) <= 1e-5 * max(1.0, abs(float(b)))
