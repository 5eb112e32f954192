"""RK4 convergence order and agreement with scipy's DOP853 on the closed loop."""

import jax
import jax.numpy as jnp
import numpy as np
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
