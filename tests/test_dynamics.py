"""The closed-form equations of motion against independent computations."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import hoopjax as hj
from hoopjax.model import dynamics, lagrangian
from hoopjax.simulation import rk4_step


def random_plant(rng):
    nominal = hj.pendulum()
    factors = rng.uniform(0.3, 3.0, size=6)
    return nominal.replace(
        m_h=nominal.m_h * factors[0],
        I_h=nominal.I_h * factors[1],
        r=nominal.r * factors[2],
        m_a=nominal.m_a * factors[3],
        I_a=nominal.I_a * factors[4],
        l=nominal.l * factors[5],
    )


def test_closed_form_equals_lagrangian_autodiff():
    rng = np.random.default_rng(0)
    closed = jax.jit(dynamics.accelerations)
    derived = jax.jit(lagrangian.accelerations)
    worst = 0.0
    for _ in range(200):
        plant = random_plant(rng)
        theta, theta_a, omega, omega_a, tau = rng.normal(size=5) * np.array([3, 3, 5, 20, 10])
        beta = rng.uniform(-1.4, 1.4)
        a = np.array(closed(plant, beta, theta_a, omega_a, tau))
        b = np.array(derived(plant, beta, theta, theta_a, omega, omega_a, tau))
        scale = max(1.0, np.abs(b).max())
        worst = max(worst, np.abs(a - b).max() / scale)
    assert worst < 1e-12, worst


def test_reduced_inertia_is_schur_complement_of_mass_matrix():
    rng = np.random.default_rng(1)
    plant = random_plant(rng)
    for theta_a in rng.uniform(-np.pi, np.pi, size=10):
        q = jnp.array([0.3, theta_a])
        mass = jax.hessian(lagrangian.kinetic_energy, argnums=2)(plant, q, jnp.zeros(2))
        schur = mass[0, 0] - mass[0, 1] ** 2 / mass[1, 1]
        np.testing.assert_allclose(dynamics.hoop_inertia(plant, theta_a), schur, rtol=1e-13)
        d_inertia = jax.grad(dynamics.hoop_inertia, argnums=1)(plant, theta_a)
        np.testing.assert_allclose(dynamics.hoop_inertia_derivative(plant, theta_a), d_inertia, atol=1e-14)


def unforced_field(plant, beta):
    def field(y, t):
        _o, omega, theta_a, omega_a = y
        omega_dot, omega_a_dot = dynamics.accelerations(plant, beta, theta_a, omega_a, 0.0)
        return (-plant.r * omega, omega_dot, omega_a, omega_a_dot), None

    return field


@pytest.mark.parametrize("beta", [0.0, 0.2])
def test_unforced_plant_conserves_energy(beta):
    """Relative drift max|E(t) - E(0)| / max T(t) < 1e-9 over 10 s at dt = 1 ms.

    The kinetic-energy scale is independent of the arbitrary zero of V.
    """
    plant = hj.pendulum().scaled(1.5)
    field = unforced_field(plant, beta)
    dt, n = 1e-3, 10_000
    y0 = tuple(jnp.asarray(v, jnp.float64) for v in (-2.0, -0.1, 1.0, 2.0))

    def body(y, _):
        y, _ = rk4_step(field, y, 0.0, dt)
        o, omega, theta_a, omega_a = y
        q, qdot = jnp.stack([-o / plant.r, theta_a]), jnp.stack([omega, omega_a])
        kinetic = lagrangian.kinetic_energy(plant, q, qdot)
        return y, (lagrangian.energy(plant, beta, *y), kinetic, theta_a)

    _, (energies, kinetic, theta_a) = jax.lax.scan(body, y0, None, length=n)
    e0 = lagrangian.energy(plant, beta, *y0)
    drift = np.max(np.abs(np.asarray(energies) - e0)) / np.max(np.asarray(kinetic))
    assert drift < 1e-9, drift
    # The actuator really swings, so kinetic and potential energy trade places.
    assert np.ptp(np.asarray(theta_a)) > 1.0
    assert np.ptp(np.asarray(kinetic)) > 0.5 * np.max(np.asarray(kinetic))


def test_static_equilibrium_on_incline():
    """At rest, sin(theta_a + beta) = M r sin(beta) / (m_a l) with the holding torque -tau_g^omega."""
    plant = hj.pendulum().scaled(1.5)
    beta = np.radians(20.0)
    theta_a = np.arcsin(dynamics.total_mass(plant) * plant.r * np.sin(beta) / (plant.m_a * plant.l)) - beta
    tau = -dynamics.gravity_torque_hoop(plant, theta_a, beta) / dynamics.input_map(plant, theta_a)
    omega_dot, omega_a_dot = lagrangian.accelerations(plant, beta, 0.0, theta_a, 0.0, 0.0, tau)
    assert abs(float(omega_dot)) < 1e-12 and abs(float(omega_a_dot)) < 1e-12
    assert np.degrees(hj.model.max_incline(hj.pendulum())) == pytest.approx(36.6, abs=0.1)
