"""The regularized geometric PID: the regularization identity and closed-loop behaviour."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import central_differences

import hoopjax as hj
from hoopjax.control import control, pid_torque
from hoopjax.model import dynamics, lagrangian


def random_states(rng, n):
    return rng.normal(size=(n, 5)) * np.array([2.0, 3.0, 2.5, 15.0, 1.0])


def covariant_error_rate(plant, controller, reference, beta, state, t, accelerations):
    """I nabla_{omega_a} omega_e = I omega_e_dot + I'/2 omega_a omega_e, from the plant's accelerations."""
    o, omega, theta_a, omega_a, o_int = state
    o_ref, o_ref_dot, o_ref_ddot = reference.derivatives(t)
    u = control(controller, o, omega, theta_a, omega_a, o_int, o_ref, o_ref_dot)
    omega_dot = accelerations(plant, beta, theta_a, omega, omega_a, u.tau)
    omega_e = omega + o_ref_dot / plant.r
    omega_e_dot = omega_dot + o_ref_ddot / plant.r
    lhs = (
        dynamics.hoop_inertia(plant, theta_a) * omega_e_dot
        + 0.5 * dynamics.hoop_inertia_derivative(plant, theta_a) * omega_a * omega_e
    )
    return lhs, pid_torque(controller, theta_a, o - o_ref, omega_e, o_int), o_ref_ddot


def closed_form(plant, beta, theta_a, omega, omega_a, tau):
    return dynamics.accelerations(plant, beta, theta_a, omega_a, tau)[0]


@jax.jit
def from_lagrangian(plant, beta, theta_a, omega, omega_a, tau):
    return lagrangian.accelerations(plant, beta, 0.0, theta_a, omega, omega_a, tau)[0]


@pytest.mark.parametrize("accelerations", [closed_form, from_lagrangian])
def test_regularization_identity_matched_level_constant_reference(accelerations):
    """eq. (IntrinsicOmegaeDy) with Delta_h = 0: I nabla omega_e = tilde_tau_u exactly."""
    plant = hj.pendulum()
    controller = hj.Controller(hj.Gains(16.0, 7.0, 4.0), plant)
    reference = hj.fixed_point(1.0)
    rng = np.random.default_rng(2)
    for state in random_states(rng, 50):
        lhs, rhs, _ = covariant_error_rate(plant, controller, reference, 0.0, state, 0.7, accelerations)
        assert abs(float(lhs - rhs)) <= 1e-12 * max(1.0, abs(float(rhs)))


def test_regularization_identity_with_incline_and_moving_reference():
    """With beta != 0 and a moving reference the residual is exactly Delta_h (inclination + tau_ref)."""
    plant = hj.pendulum()
    controller = hj.Controller(hj.Gains(16.0, 7.0, 4.0), plant)
    reference = hj.sinusoidal(1.0, 0.2)
    beta = 0.3
    rng = np.random.default_rng(3)
    for state, t in zip(random_states(rng, 30), rng.uniform(0, 30, 30), strict=False):
        lhs, rhs, o_ref_ddot = covariant_error_rate(plant, controller, reference, beta, state, t, closed_form)
        theta_a = state[2]
        delta_h = (
            dynamics.gravity_torque_hoop(plant, theta_a, beta)
            - dynamics.gravity_torque_hoop(plant, theta_a, 0.0)
            - dynamics.hoop_inertia(plant, theta_a) * (-o_ref_ddot / plant.r)
        )
        assert abs(float(lhs - rhs - delta_h)) <= 1e-12 * max(1.0, abs(float(rhs)))


def test_paper_printed_sign_breaks_the_identity():
    """As printed, eq. (TransformingControl) has -m_a r l sin(theta_a) omega_a^2: the identity then fails."""
    plant = hj.pendulum()
    controller = hj.Controller(hj.Gains(), plant)
    state = np.array([0.2, 0.5, 0.9, 6.0, 0.1])
    lhs, rhs, _ = covariant_error_rate(plant, controller, hj.fixed_point(), 0.0, state, 0.0, closed_form)
    assert abs(float(lhs - rhs)) < 1e-12
    # Flip the sign of the omega_a^2 term: the torque changes by -2 m_a r l sin(theta_a) omega_a^2,
    # which passes straight into I nabla omega_e.
    flip = -2.0 * dynamics.coupling(plant) * np.sin(state[2]) * state[3] ** 2
    o, omega, theta_a, omega_a, o_int = state
    u = control(controller, o, omega, theta_a, omega_a, o_int, 1.0, 0.0)
    tau_printed = (u.tau_u + flip) / dynamics.input_map(plant, theta_a)
    omega_dot = closed_form(plant, 0.0, theta_a, omega, omega_a, tau_printed)
    lhs_printed = (
        dynamics.hoop_inertia(plant, theta_a) * omega_dot
        + 0.5 * dynamics.hoop_inertia_derivative(plant, theta_a) * omega_a * omega
    )
    assert float(lhs_printed - rhs) == pytest.approx(flip, rel=1e-10)
    assert abs(flip) > 1.0


def test_nominal_plant_on_level_ground_converges_to_set_point():
    plant = hj.pendulum()
    controller = hj.Controller(hj.Gains(), plant)
    tr = hj.simulate(plant, controller, hj.fixed_point(1.0), 0.0, T=40.0, dt=5e-3, dtype="float64")
    o_e = np.asarray(tr.states.o - tr.o_ref)
    assert int(tr.metrics.status) == 0
    assert abs(o_e[0]) == pytest.approx(3.0)
    assert np.abs(o_e[-200:]).max() < 2e-3
    assert abs(float(tr.states.omega[-1])) < 1e-2
    assert abs(float(tr.states.o_int[-1])) < 1e-2


def test_reference_derivatives():
    ref = hj.sinusoidal(amplitude=0.7, frequency=0.3, offset=0.1)
    t = jnp.asarray(2.0)
    o, v, a = ref.derivatives(t)
    assert float(o) == pytest.approx(0.1 + 0.7 * np.sin(0.6), rel=1e-14)
    assert float(v) == pytest.approx(0.7 * 0.3 * np.cos(0.6), rel=1e-14)
    assert float(a) == pytest.approx(-0.7 * 0.09 * np.sin(0.6), rel=1e-14)
    user = hj.custom(lambda s: 0.5 * s**2)
    assert [float(x) for x in user.derivatives(t)] == pytest.approx([2.0, 2.0, 1.0])
    assert [float(x) for x in hj.linear_velocity().derivatives(t)] == pytest.approx([0.2, 0.1, 0.0])
    assert [float(x) for x in hj.fixed_point().derivatives(t)] == pytest.approx([1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="callable"):
        hj.custom(3.0)


def test_controller_needs_no_incline():
    """The control law has no beta argument; it sees only its own nominal model."""
    import inspect

    assert "beta" not in inspect.signature(control).parameters
    jax.make_jaxpr(control)(hj.Controller(), *([0.0] * 7))


def test_the_differentiable_riccati_gain_equals_scipy_and_its_derivative_finite_differences():
    """lqr_gain (Newton-Kleinman from the default design, traceable) against scipy's
    solve_continuous_are, at the default weights and at weights e^+-3 away; and its derivative
    in the weights against central differences (float64)."""
    from scipy.linalg import solve_continuous_are

    from hoopjax.control import DEFAULT_Q, DEFAULT_R, linearization, lqi
    from hoopjax.plants.hoop import lqr_gain

    with jax.enable_x64(True):
        nominal = hj.pendulum()
        A, B = linearization(nominal)
        K0 = np.asarray(lqi(nominal).K)

        def k0(q, r):
            return lqr_gain(A, B, q, r, K0)[0]

        # One program: the gain (aux) and its forward-mode derivative, as the tuner differentiates.
        gain = jax.jit(
            jax.jacfwd(lambda q, r: (k0(q, r), lqr_gain(A, B, q, r, K0)), argnums=(0, 1), has_aux=True)
        )
        f64 = lambda x: jnp.asarray(x, jnp.float64)  # noqa: E731  (strongly typed: no second compile)
        for scale in (np.exp(-3.0), 1.0, np.exp(3.0)):
            Q, R = np.asarray(DEFAULT_Q) * scale, DEFAULT_R / scale
            P = solve_continuous_are(A, B, np.diag(Q), np.array([[R]]))
            expected = (B.T @ P / R).ravel()
            K = np.asarray(gain(f64(Q), f64(R))[1])
            np.testing.assert_allclose(K, expected, rtol=1e-10)

        def value(q, r):
            return gain(q, r)[1][0]

        q, r = f64(DEFAULT_Q), f64(DEFAULT_R)
        grad_q, grad_r = gain(q, r)[0]
        # Steps of 1e-4 of each weight: central differences good to 1e-8 here (with steps of 1e-6,
        # one derivative was off by 4e-7 optimized and 1e-6 unoptimized).
        qr = jnp.concatenate([q, r[None]])
        expected = central_differences(lambda x: value(x[:5], x[5]), qr, relative_step=1e-4)
        np.testing.assert_allclose(jnp.append(grad_q, grad_r), expected, rtol=1e-7)
