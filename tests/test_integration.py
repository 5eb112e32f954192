"""RK4 convergence order and agreement with scipy's DOP853 on the closed loop."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import hoopjax as hj
from hoopjax.simulation import State, closed_loop, rollout, vector_field


def paper_system(scale=1.5):
    nominal = hj.pendulum()
    return closed_loop(
        plant=nominal.scaled(scale),
        controller=hj.Controller(hj.Gains(), nominal),
        reference=hj.sinusoidal(),
        beta=np.radians(20.0),
    )


X0 = State(*(jnp.asarray(v, jnp.float64) for v in hj.PAPER_INITIAL_STATE))


def end_state(system, T, n):
    run = jax.jit(lambda s, dt: rollout(s, X0, dt, n_steps=n, record=True)[0].states)
    states = run(system, T / n)
    return np.array([np.asarray(x)[-1] for x in states])


def test_rk4_is_fourth_order():
    """Errors at dt = 1, 0.5, 0.25 ms against dt = 1/32 ms shrink 16-fold per halving."""
    system = paper_system()
    T = 1.0
    exact = end_state(system, T, 32_000)
    errors = [np.abs(end_state(system, T, n) - exact).max() for n in (1000, 2000, 4000)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 3.8) and np.all(orders < 4.2), (errors, orders)


def test_closed_loop_matches_scipy_dop853():
    """Nominal plant on the 20 deg incline tracking the sinusoid: the actuator settles."""
    system = paper_system(scale=1.0)
    T = 10.0
    field = jax.jit(lambda y, t: jnp.stack(vector_field(system, State(*y), t)[0]))

    def rhs(t, y):
        return np.asarray(field(jnp.asarray(y), jnp.asarray(t)))

    sol = solve_ivp(rhs, (0.0, T), np.asarray(jnp.stack(X0)), method="DOP853", rtol=1e-12, atol=1e-12)
    assert sol.success
    ours = end_state(system, T, 20_000)  # dt = 0.5 ms
    np.testing.assert_allclose(ours, sol.y[:, -1], rtol=0, atol=1e-9)
    # A converging case: the tracking error has shrunk well below its initial 2 m.
    assert abs(sol.y[0, -1] - np.sin(0.2 * T)) < 0.15 * 2.0


def test_the_rolled_stages_are_the_closed_form_step():
    """``rk4_step(..., rolled=True)`` (the four stages as one loop, the sphere's) equals the
    closed form on a pytree field with a time dependence to rounding (a float32 leaf beside
    float64 ones, a Python float time), keeps each leaf's dtype, and returns the first stage's
    aux; over 200 steps the two stay within rounding of each other."""
    from hoopjax.core import rk4_step

    def field(y, t):
        a, (b, c) = y
        slopes = (jnp.sum(b) * jnp.cos(a) - 0.3 * t, (-jnp.sin(a) * b, (a.astype(c.dtype) - c) * c + t))
        return slopes, (a + t, jnp.sum(b))

    y = (jnp.asarray(0.7), (jnp.asarray([0.2, -1.1]), jnp.asarray([0.5, 2.0], jnp.float32)))
    step = jax.jit(lambda y, t, rolled: rk4_step(field, y, t, 0.01, rolled=rolled), static_argnums=2)
    closed, rolled = (step(y, 0.25, r) for r in (False, True))
    for c, r in zip(jax.tree_util.tree_leaves(closed), jax.tree_util.tree_leaves(rolled), strict=True):
        assert c.dtype == r.dtype
        np.testing.assert_allclose(r, c, rtol=4 * np.finfo(c.dtype).eps, atol=0)
    np.testing.assert_array_equal(rolled[1][0], y[0] + 0.25)  # aux of the first stage, at (y, t)
    with pytest.raises(ValueError, match="floating leaves only"):
        rk4_step(field, (y[0], (y[1][0], jnp.asarray([1, 2]))), 0.0, 0.01, rolled=True)

    def run(rolled, y):
        return jax.lax.fori_loop(
            0, 200, lambda k, y_: rk4_step(field, y_, k * 0.01, 0.01, rolled=rolled)[0], y
        )

    ends = [jax.jit(run, static_argnums=0)(r, y) for r in (False, True)]
    for c, r in zip(*map(jax.tree_util.tree_leaves, ends), strict=True):
        np.testing.assert_allclose(r, c, rtol=1e-5 if c.dtype == jnp.float32 else 1e-12)


def test_a_carry_made_to_depend_on_its_sources_keeps_its_values_and_types():
    """``depending_on`` changes no bit (signed zero, NaN, inf; even with sources holding both
    infinities), keeps dtypes and weak types, leaves counters and keys alone, and gives the
    carry its sources' batching and derivatives (with no derivative of its own)."""
    from hoopjax._pytree import depending_on

    x = jnp.asarray([-0.0, jnp.nan, jnp.inf, -1.5], jnp.float32)
    sources = (jnp.asarray([jnp.inf, -jnp.inf]), 2.0)
    tree = (x, 3.0, jnp.asarray(4, jnp.int32), jax.random.key(1), jnp.asarray(2.0))
    for out in (depending_on(tree, sources), jax.jit(depending_on)(tree, sources)):
        np.testing.assert_array_equal(out[0], x)
        assert np.array_equal(np.signbit(out[0]), np.signbit(x)) and out[0].dtype == jnp.float32
        assert out[1] == 3.0 and out[2].dtype == jnp.int32 and out[4].dtype == jnp.float64
        assert jax.random.key_data(out[3]).tolist() == jax.random.key_data(tree[3]).tolist()
    assert depending_on((), sources) == () and depending_on(tree, (jnp.asarray(1),)) is tree
    # Batched and differentiated with the sources (the plain leaf is neither): a batched output
    # refuses vmap's out_axes=None, and the tangent's program reads the sources' tangent.
    seeded, plain = (lambda s: depending_on(x, s)), (lambda s: x)
    jax.vmap(plain, out_axes=None)(jnp.ones((5, 2)))
    with pytest.raises(ValueError, match="out_axes"):
        jax.vmap(seeded, out_axes=None)(jnp.ones((5, 2)))

    def reads_tangent(f):
        jaxpr = jax.make_jaxpr(lambda t: jax.jvp(f, (sources[0],), (t,))[1])(jnp.ones(2)).jaxpr
        return any(jaxpr.invars[0] in eqn.invars for eqn in jaxpr.eqns)

    assert reads_tangent(seeded) and not reads_tangent(plain)
    value, tangent = jax.jvp(seeded, (sources[0],), (jnp.ones(2),))
    np.testing.assert_array_equal(value, x)
    np.testing.assert_array_equal(tangent, jnp.zeros(4))
