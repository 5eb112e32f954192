"""The spherical robot's equations of motion: Newton-Euler (``dynamics``) equals Lagrange-d'Alembert
(``lagrangian``, autodiff of the kinetic energy with the rolling constraint) on random states; the
power balance holds; energy is conserved without torque; in the e1-e3 plane the sphere is the hoop.
(float64; one compiled program per property, vmapped over the states.)"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import hoopjax as hj
from hoopjax.plants.hoop import dynamics as hoop_dynamics
from hoopjax.plants.sphere import dynamics, lagrangian
from hoopjax.plants.sphere._params import SphereParams

PLANT = jax.tree_util.tree_map(jnp.float64, SphereParams())
N = 16


def random_states(seed, n=N):
    """``n`` states with random attitudes and speeds of a few rad/s, torques, slopes and directions."""
    rng = np.random.default_rng(seed)

    def unit(shape):
        v = rng.normal(size=shape)
        return v / np.linalg.norm(v, axis=-1, keepdims=True)

    x = dynamics.SphereState(
        p=rng.normal(size=(n, 2)),
        q_s=unit((n, 4)),
        q_a=unit((n, 4)),
        omega_s=3.0 * rng.normal(size=(n, 3)),
        omega_a=3.0 * rng.normal(size=(n, 3)),
    )
    x = jax.tree_util.tree_map(jnp.asarray, x)
    return (
        x,
        jnp.asarray(rng.normal(size=(n, 3))),
        jnp.asarray(rng.uniform(-0.5, 0.5, n)),
        jnp.asarray(rng.uniform(-np.pi, np.pi, n)),
    )


def both_derivations(x, tau, beta, psi):
    """At one state: the accelerations by Newton-Euler and by Lagrange-d'Alembert, the residual of
    the power balance dE/dt - tau . (omega_a - omega_s), and the mass matrix."""
    closed = jnp.concatenate(dynamics.accelerations(PLANT, x, tau, beta, psi))
    derived = jnp.concatenate(lagrangian.accelerations(PLANT, x, tau, beta, psi))
    field = dynamics.vector_field(PLANT, x, tau, beta, psi)
    dE = jax.jvp(lambda s: dynamics.energy(PLANT, s, beta, psi), (x,), (field,))[1]
    return closed, derived, dE - jnp.dot(tau, x.omega_a - x.omega_s), dynamics.mass_matrix(PLANT, x.q_a)


def hoop_and_its_sphere():
    """The nominal hoop and the sphere made of its parts (m_s = m_h, I_s = I_h, J_1 = J_2 = I_a, the
    same m_a, l, r, g), in float64."""
    hoop = jax.tree_util.tree_map(jnp.float64, hj.pendulum())
    return hoop, PLANT.replace(
        m_s=hoop.m_h, I_s=hoop.I_h, r=hoop.r, m_a=hoop.m_a, J_1=hoop.I_a, J_2=hoop.I_a, l=hoop.l, g=hoop.g
    )


def in_plane(o, omega, theta_a, omega_a, o_ref, o_ref_dot):
    """The sphere's state and reference for the hoop's (o, omega, theta_a, omega_a) and
    (o_ref, o_ref_dot): o = x, omega = -omega_s2, theta_a about -e2, omega_a = -omega_a2."""
    z = jnp.zeros(())
    x = dynamics.SphereState(
        p=jnp.stack([o, z]),
        q_s=jnp.asarray([1.0, 0.0, 0.0, 0.0]),
        q_a=jnp.stack([jnp.cos(-theta_a / 2), z, jnp.sin(-theta_a / 2), z]),
        omega_s=jnp.stack([z, -omega, z]),
        omega_a=jnp.stack([z, -omega_a, z]),
    )
    return x, (jnp.stack([o_ref, z]), jnp.stack([o_ref_dot, z]), jnp.zeros(2))


def test_newton_euler_equals_lagrange_d_alembert_and_the_power_balance_holds():
    """The two derivations agree to 1e-12 rad/s^2; dE/dt = tau . (omega_a - omega_s) to 1e-12 W; the
    mass matrix is symmetric positive definite."""
    closed, derived, power_residual, M = jax.jit(jax.vmap(both_derivations))(*random_states(0))
    assert float(jnp.max(jnp.abs(closed))) > 1.0  # the states move
    np.testing.assert_allclose(closed, derived, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(power_residual, 0.0, atol=1e-12)
    np.testing.assert_allclose(M, jnp.swapaxes(M, 1, 2), atol=1e-15)
    assert float(jnp.min(jnp.linalg.eigvalsh(M))) > 0


def test_with_friction_the_derivations_agree_and_only_the_motor_adds_energy():
    """A torque on the shell (rolling resistance) and the geared rotors of DC motors: Newton-Euler
    equals Lagrange-d'Alembert to 1e-12; through the plant's field with a Friction and the rotors,
    the energy (theirs included) changes at tau . w plus the friction's power, which is negative."""
    from hoopjax.core import Friction
    from hoopjax.plants.sphere import Sphere
    from hoopjax.plants.sphere._friction import joint_friction_torque, rolling_resistance_torque

    x, tau, beta, psi = random_states(3)
    shell_torque = jax.random.normal(jax.random.key(0), (N, 3), jnp.float64)
    friction = Friction(viscous=0.02, coulomb=0.05, rolling=0.01, smoothing_speed=0.1)
    friction = jax.tree_util.tree_map(jnp.float64, friction)

    rotor = jnp.float64(0.03)  # kg m^2: n^2 J_m, a 46:1 gear on a 1.42e-5 kg m^2 rotor

    def both(x, tau, beta, psi, shell_torque):
        closed = jnp.concatenate(dynamics.accelerations(PLANT, x, tau, beta, psi, shell_torque, rotor))
        derived = jnp.concatenate(lagrangian.accelerations(PLANT, x, tau, beta, psi, shell_torque, rotor))
        plant = Sphere(params=PLANT, beta=beta, psi=psi)
        field = plant.field(x, tau, friction, rotor)
        dE = jax.jvp(lambda s: dynamics.energy(PLANT, s, beta, psi, rotor), (x,), (field,))[1]
        w = plant.joint_speed(x)
        loads = jnp.dot(joint_friction_torque(friction, w), w) + jnp.dot(
            rolling_resistance_torque(friction, PLANT, beta, x.omega_s), x.omega_s
        )
        return closed, derived, dE - jnp.dot(tau, w), loads

    closed, derived, friction_power, loads = jax.jit(jax.vmap(both))(x, tau, beta, psi, shell_torque)
    np.testing.assert_allclose(closed, derived, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(friction_power, loads, rtol=1e-10, atol=1e-12)
    assert np.all(friction_power < 0)
    without = jax.vmap(lambda x, tau, b, s: jnp.concatenate(dynamics.accelerations(PLANT, x, tau, b, s)))
    assert float(jnp.max(jnp.abs(closed - without(x, tau, beta, psi)))) > 1e-2  # the rotors matter


def test_at_rest_the_shell_starts_down_the_slope_whatever_its_direction():
    """At rest with the pendulum upright in the plane frame (J_1 = J_2: the robot is symmetric about
    e3), the shell centre accelerates along -(cos psi, sin psi) with the same magnitude for every psi."""
    identity = jnp.asarray([1.0, 0.0, 0.0, 0.0])
    rest = dynamics.SphereState(jnp.zeros(2), identity, identity, jnp.zeros(3), jnp.zeros(3))
    psi = jnp.linspace(-np.pi, np.pi, 9)

    def centre_acceleration(psi):
        domega_s, _ = dynamics.accelerations(PLANT, rest, jnp.zeros(3), 0.2, psi)
        return dynamics.shell_velocity(PLANT, domega_s)  # r omega_s_dot x e3: linear in omega_s

    a = jax.jit(jax.vmap(centre_acceleration))(psi)
    downhill = -jnp.stack([jnp.cos(psi), jnp.sin(psi)], -1)
    np.testing.assert_allclose(a, jnp.linalg.norm(a[0]) * downhill, rtol=1e-12, atol=1e-13)
    assert float(jnp.linalg.norm(a[0])) > 0.1


def test_in_the_e1_e3_plane_the_sphere_is_the_hoop():
    """With m_s = m_h, I_s = I_h, J_2 = I_a, the same m_a, l, r, a slope along e1 and motion about
    e2 only, the sphere's accelerations are the hoop's (o = x, omega = -omega_s2, theta_a about -e2,
    omega_a = -omega_a2, the hoop's torque tau on the hoop = the sphere's tau_2) to 1e-12, and none
    leaves the plane."""
    hoop, sphere = hoop_and_its_sphere()
    rng = np.random.default_rng(1)
    o, omega, theta_a, omega_a, tau = (jnp.asarray(v) for v in rng.normal(size=(5, N)))
    beta = jnp.asarray(rng.uniform(-0.5, 0.5, N))

    def about_e2(angle):  # the quaternion of a rotation by ``angle`` about e2
        zero = jnp.zeros_like(angle)
        return jnp.stack([jnp.cos(angle / 2), zero, jnp.sin(angle / 2), zero], -1)

    def on_e2(v):
        zero = jnp.zeros_like(v)
        return jnp.stack([zero, v, zero], -1)

    x = dynamics.SphereState(
        p=jnp.stack([o, jnp.zeros_like(o)], -1),
        q_s=about_e2(o / hoop.r),
        q_a=about_e2(-theta_a),
        omega_s=on_e2(-omega),
        omega_a=on_e2(-omega_a),
    )
    accelerations = jax.vmap(dynamics.accelerations, in_axes=(None, 0, 0, 0, None))
    domega_s, domega_a = jax.jit(accelerations)(sphere, x, on_e2(tau), beta, 0.0)
    hoop_accelerations = jax.vmap(hoop_dynamics.accelerations, in_axes=(None, 0, 0, 0, 0))
    expected = hoop_accelerations(hoop, beta, theta_a, omega_a, tau)
    np.testing.assert_allclose(-domega_s[:, 1], expected[0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(-domega_a[:, 1], expected[1], rtol=1e-12, atol=1e-12)
    assert np.all(domega_s[:, ::2] == 0) and np.all(domega_a[:, ::2] == 0)
    velocity = jax.vmap(dynamics.shell_velocity, in_axes=(None, 0))(sphere, x.omega_s)
    np.testing.assert_allclose(velocity[:, 0], -hoop.r * omega, rtol=1e-15)  # do/dt = -r omega
    # With joint friction and rolling resistance, through each plant's own field.
    from hoopjax.core import Friction
    from hoopjax.plants.hoop import Hoop, PlantState
    from hoopjax.plants.sphere import Sphere

    friction = jax.tree_util.tree_map(jnp.float64, Friction(0.02, 0.05, 0.01, 0.1))

    def fields(x, hoop_state, tau, beta, rotor):  # and a geared DC motor's rotor on the joint
        s = Sphere(params=sphere, beta=beta, psi=jnp.float64(0.0)).field(x, on_e2(tau), friction, rotor)
        h = Hoop(params=hoop, beta=beta).field(hoop_state, tau, friction, rotor)
        return s, h

    hoop_state = PlantState(o, omega, theta_a, omega_a)
    for rotor in (None, jnp.float64(0.03)):
        s, h = jax.jit(jax.vmap(fields, in_axes=(0, 0, 0, 0, None)))(x, hoop_state, tau, beta, rotor)
        np.testing.assert_allclose(-s.omega_s[:, 1], h.omega, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(-s.omega_a[:, 1], h.omega_a, rtol=1e-12, atol=1e-12)
        assert np.all(s.omega_s[:, ::2] == 0) and np.all(s.omega_a[:, ::2] == 0)  # still in the plane
        assert float(jnp.max(jnp.abs(h.omega - expected[0]))) > 1e-3  # the loads matter


def test_without_torque_energy_is_conserved_in_full_3d_motion():
    """RK4 at dt = 0.5 ms over 10 s of rolling, spinning and swinging on a 0.2 rad slope: the energy
    drifts by less than 1e-9 of itself (float64)."""
    x, _, _, _ = random_states(2, n=1)
    x0 = jax.tree_util.tree_map(lambda v: v[0], x)._replace(p=jnp.zeros(2))
    beta, psi, dt, steps = 0.2, 0.7, 5e-4, 20000
    zero = jnp.zeros(3)

    def field(s):
        return dynamics.vector_field(PLANT, s, zero, beta, psi)

    from hoopjax.core import rk4_step

    def step(s, _):
        s, _ = rk4_step(lambda y, t: (field(y), ()), s, 0.0, dt)
        return s, dynamics.energy(PLANT, s, beta, psi)

    end, energies = jax.jit(lambda s: jax.lax.scan(step, s, None, length=steps))(x0)
    start = dynamics.energy(PLANT, x0, beta, psi)
    assert float(jnp.linalg.norm(end.p)) > 10.0  # it rolled far down the slope
    assert float(jnp.max(jnp.abs(energies - start))) < 1e-9 * abs(float(start))


def held_torque_replay():
    """The sphere driven open loop through the core's loop by a held torque (0.3, -0.5, 0.2) N m for
    2 s at dt = 1 ms on a 0.1 rad slope rising along 0.4 rad: (system, x0, dt, trajectory, metrics,
    the energy at every sample, the motor's work by the trapezoid rule over the samples)."""
    from hoopjax.core import ClosedLoop, CommandReplay, custom, rollout
    from hoopjax.plants.sphere import Sphere

    plant = Sphere(params=PLANT, beta=jnp.float64(0.1), psi=jnp.float64(0.4))
    tau = jnp.asarray([0.3, -0.5, 0.2])
    replay = CommandReplay(times=jnp.zeros(1), commands=tau[None, :], half_step=jnp.float64(5e-4))
    system = ClosedLoop(plant=plant, controller=replay, reference=custom(lambda t: jnp.zeros(2) * t))
    identity = jnp.asarray([1.0, 0.0, 0.0, 0.0])
    x0 = dynamics.SphereState(jnp.zeros(2), identity, identity, jnp.zeros(3), jnp.zeros(3))
    dt = 1e-3
    run = jax.jit(rollout, static_argnames=("n_steps", "record"))
    trajectory, metrics = run(system, x0, dt, n_steps=2000, record=True, omega_a_limit=jnp.inf)
    s = trajectory.states
    energies = jax.vmap(lambda state: dynamics.energy(PLANT, state, plant.beta, plant.psi))(s)
    power = jnp.sum(tau * (s.omega_a - s.omega_s), axis=-1)
    work = dt * (jnp.sum(power) - 0.5 * (power[0] + power[-1]))
    return system, x0, dt, trajectory, metrics, energies, work


def test_through_the_core_loop_a_replayed_torque_does_the_work_it_should_and_attitudes_stay_unit():
    """The sphere as a core plant (:class:`Sphere`), driven open loop by a held three-torque command
    (:class:`hoopjax.core.CommandReplay`) for 2 s: the energy gained equals the motor's work
    integral of tau . (omega_a - omega_s) (trapezoid over the recorded samples) to 1e-6 of it, and the
    retracted quaternions stay unit to 1e-15; bad initial states and parameters are refused."""
    from hoopjax.core import simulate
    from hoopjax.plants.sphere import Sphere

    system, x0, dt, trajectory, metrics, energies, work = held_torque_replay()
    states, tau = trajectory.states, system.controller.commands[0]
    assert int(metrics.status) == 0 and np.allclose(np.asarray(trajectory.tau), tau)
    assert abs(float(work)) > 0.1  # the motor did work
    assert abs(float(energies[-1] - energies[0] - work)) < 1e-6 * abs(float(work))
    for q in (states.q_s, states.q_a):
        np.testing.assert_allclose(jnp.linalg.norm(q, axis=-1), 1.0, atol=1e-15)
    assert 0 < float(metrics.max_excursion) < 1  # the pendulum swung up from hanging, not over
    for bad, message in (
        (x0._replace(q_s=jnp.asarray([1.0, 0.1, 0.0, 0.0])), "x0.q_s must be a unit quaternion"),
        (x0._replace(p=jnp.zeros(3)), "x0.p must have 2 components"),
        ((0.0, 0.0), "the sphere's initial state is a SphereState"),
    ):
        with pytest.raises(ValueError, match=message):  # at the boundary, before any compile
            simulate(system, bad, T=0.01, dt=dt, dtype=jnp.float64)
    for params, message in (
        (PLANT.replace(m_s=-1.0), "m_s must be positive"),
        (PLANT.replace(J_3=0.1), "J_3 = 0.1 exceeds the sum of the other two"),
    ):
        with pytest.raises(ValueError, match=message):
            Sphere(params=params).validate()


def test_in_the_e1_e3_plane_the_sphere_pid_is_the_hoop_pid():
    """The sphere's regularized geometric PID (computed from its 3 x 3 shell equation and the
    pendulum's attitude by autodiff) equals the hoop's closed-form law of eq. (TransformingControl)
    on in-plane states, with the integral v_I2 = -o_I: the torque tau_2 = tau and dv_I2/dt = -do_I/dt
    to 1e-12, nothing out of the plane; and its gain checks refuse bad gains."""
    from hoopjax.core import Gains
    from hoopjax.plants.hoop import GeometricPID, control
    from hoopjax.plants.sphere._pid import SpherePID, SpherePIDState

    hoop, sphere = hoop_and_its_sphere()
    gains = jax.tree_util.tree_map(jnp.float64, Gains(16.0, 7.0, 4.0))
    rng = np.random.default_rng(4)
    o, omega, theta_a, omega_a, o_int, o_ref, o_ref_dot = (jnp.asarray(v) for v in rng.normal(size=(7, N)))

    def one(o, omega, theta_a, omega_a, o_int, o_ref, o_ref_dot):
        z = jnp.zeros(())
        x, ref = in_plane(o, omega, theta_a, omega_a, o_ref, o_ref_dot)
        state = SpherePIDState(v_int=jnp.stack([z, -o_int, z]))
        tau, dstate = SpherePID(gains=gains, nominal=sphere).evaluate(state, x, ref)
        expected = control(GeometricPID(gains, hoop), o, omega, theta_a, omega_a, o_int, o_ref, o_ref_dot)
        return tau, dstate.v_int, expected.tau, expected.o_int_dot

    args = (o, omega, theta_a, omega_a, o_int, o_ref, o_ref_dot)
    tau, v_int_dot, hoop_tau, o_int_dot = jax.jit(jax.vmap(one))(*args)
    assert float(jnp.max(jnp.abs(hoop_tau))) > 0.1
    np.testing.assert_allclose(tau[:, 1], hoop_tau, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(-v_int_dot[:, 1], o_int_dot, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(tau[:, ::2], 0.0, atol=1e-12)
    np.testing.assert_allclose(v_int_dot[:, ::2], 0.0, atol=1e-12)
    with pytest.raises(ValueError, match="kd must be positive"):
        SpherePID(gains=Gains(16.0, -7.0, 4.0)).validate()


def test_the_nominal_sphere_settles_from_three_metres_on_a_ten_degree_incline_rising_four_ways():
    """The geometric PID with the paper's gains on the nominal sphere, from (-3, 0) m at rest to the
    origin, the plane rising 10 deg along four directions psi: every rollout ends within 1 cm after
    50 s (dt = 5 ms; integral action removes the incline's steady error, k_I = 0 leaves one);
    mirror directions give mirror results; the pendulum swings at most a little above horizontal
    at bounded speed (status ok) and ends, in the plane (psi = 0), at the tilt from the vertical
    that holds the shell on the slope, sin(tilt) = (m_s + m_a) r sin(beta) / (m_a l) (the zero
    dynamics' equilibrium)."""
    from hoopjax.core import ClosedLoop, Gains, fixed_point, rollout
    from hoopjax.plants.sphere import Sphere, SpherePID

    beta = np.radians(10.0)
    psi = jnp.radians(jnp.asarray([0.0, 45.0, 180.0, 315.0]))
    identity = jnp.asarray([1.0, 0.0, 0.0, 0.0])
    x0 = dynamics.SphereState(jnp.asarray([-3.0, 0.0]), identity, identity, jnp.zeros(3), jnp.zeros(3))

    def run(psi, ki):
        system = ClosedLoop(
            plant=Sphere(params=PLANT, beta=jnp.float64(beta), psi=psi),
            controller=SpherePID(gains=Gains(jnp.float64(16.0), jnp.float64(7.0), ki), nominal=PLANT),
            reference=fixed_point(jnp.zeros(2)),
        )
        trajectory, metrics = rollout(system, x0, 5e-3, n_steps=10000)
        return metrics, jax.tree_util.tree_map(lambda v: v[-1], trajectory.states)

    # One program: the four directions with the paper's k_I, and psi = 0 without integral action.
    metrics, end = jax.jit(jax.vmap(run))(jnp.append(psi, 0.0), jnp.asarray([4.0, 4.0, 4.0, 4.0, 0.0]))
    assert np.all(np.asarray(metrics.status) == 0)  # |omega_a| stayed below 100 rad/s: bounded
    error = np.asarray(metrics.final_abs_error)
    assert np.all(error[:4] < 0.01), error
    assert error[4] > 10 * error[0]  # without integral action the incline leaves an error
    np.testing.assert_allclose(error[1], error[3], rtol=1e-6)  # psi and -psi mirror
    b3 = dynamics.rotation(end.q_a[0])[:, 2]  # psi = 0: the motion stays in the e1-e3 plane
    down = -np.asarray([np.sin(beta), 0.0, np.cos(beta)])
    hold = np.arcsin((PLANT.m_s + PLANT.m_a) * PLANT.r * np.sin(beta) / (PLANT.m_a * PLANT.l))
    np.testing.assert_allclose(np.arccos(np.dot(-np.asarray(b3), down)), hold, atol=5e-3)  # 0.3 deg
    assert np.all(np.asarray(metrics.max_excursion[:4]) < 0.6)  # at most 11.5 deg above horizontal


def test_the_sphere_gain_conditions_reduce_to_the_hoop_s_in_the_plane():
    """The sphere's constants (the extremes of its rolling metric K_r and of its connection term
    over every pendulum attitude): delta equals the hoop's closed form for the hoop's pendulum; the
    connection term of a tilt in the e1-e3 plane under a rate about e2 is the hoop's Gamma; the
    pendulum's spin inertia J_3 changes nothing; mu is 1 + k_X max |Gamma| of the hoop, in closed form
    (the Corollary's printed mu, the hoop's default, differs by a factor sqrt(I_a + m_a l^2) in its
    second term: docs/model.md); the paper's gains hold; the spin's rows of the shell equation are
    decoupled."""
    from hoopjax.conditions import default_constants as hoop_constants
    from hoopjax.core import Gains
    from hoopjax.core.conditions import bounds
    from hoopjax.plants.sphere import conditions

    hoop, sphere = hoop_and_its_sphere()
    c, expected = conditions.default_constants(sphere), hoop_constants(hoop)
    np.testing.assert_allclose(c.delta, expected.delta, rtol=1e-12)
    # mu: 1 + k_X max |Gamma|, the hoop's largest connection coefficient in closed form (at 37 deg);
    # the Corollary's printed formula (the hoop's default) is that times sqrt(I_a + m_a l^2).
    J = hoop.I_a + hoop.m_a * hoop.l**2
    coupling, inertia = (hoop.m_a * hoop.r * hoop.l) ** 2 / J, hoop.I_h + (hoop.m_h + hoop.m_a) * hoop.r**2
    gamma_max = coupling / (2 * np.sqrt(inertia * (inertia - coupling)))
    np.testing.assert_allclose(c.mu, 1 + 100.0 * gamma_max, rtol=1e-12)
    np.testing.assert_allclose(expected.mu, 1 + 100.0 * gamma_max * np.sqrt(J), rtol=1e-12)
    assert float(c.r) == float(hoop.r)
    theta = jnp.linspace(0.1, 3.0, 7)
    e2 = jnp.asarray([[0.0, 1.0, 0.0]])
    in_plane = jax.jit(
        jax.vmap(lambda t: conditions._at_attitude(sphere, conditions.attitude(t, 0.0 * t), e2)[1])
    )
    norms = in_plane(theta)
    np.testing.assert_allclose(norms, jnp.abs(hoop_dynamics.christoffel(hoop, theta)), rtol=1e-10)
    spun = conditions.metric_extremes(sphere.replace(J_3=jnp.float64(0.06)))
    np.testing.assert_allclose(spun, conditions.metric_extremes(sphere), rtol=1e-12)
    assert bool(bounds(jax.tree_util.tree_map(jnp.float64, Gains()), c).satisfied)
    with pytest.raises(ValueError, match=r"delta must be in \[0, 1\)"):
        conditions.default_constants(sphere, delta=1.0)
    # The spin is decoupled: K's third row and column are (0, 0, I_s) and B's third row is e3, on
    # random attitudes and rates.
    from hoopjax.plants.sphere._shell import shell_equation

    x, _, _, _ = random_states(6)
    K, B, h = jax.jit(jax.vmap(lambda q, w: shell_equation(PLANT, q, w, 0.3, 1.1)))(x.q_a, x.omega_a)
    np.testing.assert_allclose(K[:, 2], np.broadcast_to([0.0, 0.0, float(PLANT.I_s)], (N, 3)), atol=1e-15)
    np.testing.assert_allclose(K[:, :, 2], K[:, 2], atol=1e-15)
    np.testing.assert_allclose(B[:, 2], np.broadcast_to([0.0, 0.0, 1.0], (N, 3)), atol=1e-15)
    np.testing.assert_allclose(h[:, 2], 0.0, atol=1e-12)


def test_the_closed_form_shell_equation_and_its_rate_equal_autodiff_of_the_mass_matrix():
    """K, B and h from the closed-form blocks equal the Schur complement of dynamics.mass_matrix
    solved by LAPACK, and dK/dt (closed form, along the pendulum's rate) equals forward-mode
    autodiff of K along the quaternion's rate, on random attitudes and rates (float64)."""
    from hoopjax.plants.sphere._shell import shell_equation, shell_equation_rate

    x, _, beta, psi = random_states(7)

    def by_lapack(q, w, b, s):
        M = dynamics.mass_matrix(PLANT, q)
        zero = jnp.zeros(3)
        state = dynamics.SphereState(jnp.zeros(2), jnp.asarray([1.0, 0.0, 0.0, 0.0]), q, zero, w)
        f = dynamics.generalized_forces(PLANT, state, zero, b, s)
        C = jnp.linalg.solve(M[3:, 3:], M[3:, :3]).T  # M_sa M_aa^-1 (M_aa symmetric)
        return M[:3, :3] - C @ M[3:, :3], jnp.eye(3) + C, f[:3] - C @ f[3:]

    def rate_by_autodiff(q, w):
        K = lambda q_: shell_equation(PLANT, q_, w)[0]  # noqa: E731
        return jax.jvp(K, (q,), (dynamics.quaternion_rate(q, w),))[1]

    closed = jax.jit(jax.vmap(lambda q, w, b, s: shell_equation_rate(PLANT, q, w, beta=b, psi=s)))
    K, B, h, dK = closed(x.q_a, x.omega_a, beta, psi)
    for got, expected in zip((K, B, h), jax.vmap(by_lapack)(x.q_a, x.omega_a, beta, psi), strict=True):
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(dK, jax.vmap(rate_by_autodiff)(x.q_a, x.omega_a), rtol=1e-11, atol=1e-12)
    # Off the unit sphere too (where RK4's stages evaluate the controller), and dK is not zero.
    q = x.q_a * jnp.linspace(0.9, 1.1, N)[:, None]
    dK = closed(q, x.omega_a, beta, psi)[3]
    np.testing.assert_allclose(dK, jax.vmap(rate_by_autodiff)(q, x.omega_a), rtol=1e-11, atol=1e-12)
    assert np.min(np.max(np.abs(np.asarray(dK)), axis=(1, 2))) > 1e-3


def test_the_sphere_lqi_is_the_hoop_s_in_the_plane_and_tracks_in_3d():
    """The LQI designed by autodiff of the sphere's 3-D equations at the hanging equilibrium equals
    the hoop's LQI on in-plane states (tau_2 = tau, 1e-9: two Riccati solutions); its closed loop is
    stable and its pair controllable, while with the pendulum's yaw rate kept the total spin is an
    uncontrollable mode; and it brings the nominal sphere from 1 m to the target in 3-D on a 5 deg
    incline."""
    from hoopjax.core import ClosedLoop, fixed_point, rollout
    from hoopjax.plants.hoop import LQIState
    from hoopjax.plants.hoop import lqi as hoop_lqi
    from hoopjax.plants.sphere import Sphere, SphereLQIState, lqi
    from hoopjax.plants.sphere._lqi import full_linearization, linearization

    hoop, sphere = hoop_and_its_sphere()
    design, expected = lqi(sphere), hoop_lqi(hoop)
    A, B = linearization(sphere)
    assert np.max(np.linalg.eigvals(A - B @ np.asarray(design.K)).real) < 0  # stable
    controllability = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(A.shape[0])])
    assert np.linalg.matrix_rank(controllability) == A.shape[0]
    # Keeping the pendulum's yaw rate, the total spin I_s omega_s3 + J_3 omega_a3 is conserved: a
    # left null vector of both matrices, an uncontrollable mode at 0, so no stabilizing LQR exists.
    full_A, full_B = full_linearization(sphere)
    total_spin = np.zeros(11)
    total_spin[7], total_spin[10] = float(sphere.I_s), float(sphere.J_3)  # omega_s3, omega_a3
    np.testing.assert_allclose(total_spin @ full_B, 0.0, atol=1e-12)
    np.testing.assert_allclose(total_spin @ full_A, 0.0, atol=1e-12)
    rng = np.random.default_rng(5)
    o, omega, theta_a, omega_a, xi, o_ref, o_ref_dot = (jnp.asarray(v) for v in 0.3 * rng.normal(size=(7, N)))

    def one(o, omega, theta_a, omega_a, xi, o_ref, o_ref_dot):
        z = jnp.zeros(())
        x, ref = in_plane(o, omega, theta_a, omega_a, o_ref, o_ref_dot)
        tau, _ = design.evaluate(SphereLQIState(xi=jnp.stack([xi, z])), x, ref)
        hoop_state = hj.State(o, omega, theta_a, omega_a, xi)
        hoop_tau, _ = expected.evaluate(LQIState(xi=xi), hoop_state, (o_ref, o_ref_dot, z))
        return tau, hoop_tau

    tau, hoop_tau = jax.jit(jax.vmap(one))(o, omega, theta_a, omega_a, xi, o_ref, o_ref_dot)
    assert float(jnp.max(jnp.abs(hoop_tau))) > 0.1
    np.testing.assert_allclose(tau[:, 1], hoop_tau, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(tau[:, ::2], 0.0, atol=1e-9)
    identity = jnp.asarray([1.0, 0.0, 0.0, 0.0])
    x0 = dynamics.SphereState(jnp.asarray([-0.6, 0.8]), identity, identity, jnp.zeros(3), jnp.zeros(3))
    system = ClosedLoop(
        plant=Sphere(params=PLANT, beta=jnp.float64(np.radians(5.0)), psi=jnp.float64(1.0)),
        controller=lqi(PLANT),
        reference=fixed_point(jnp.zeros(2)),
    )
    _, metrics = jax.jit(rollout, static_argnames=("n_steps", "record"))(
        system, x0, 5e-3, n_steps=6000, record=False
    )
    assert int(metrics.status) == 0 and float(metrics.final_abs_error) < 0.01


def test_the_scenarios_start_where_they_say_and_their_figure_draws(tmp_path):
    """Each scenario's reference and start (the circle through the origin at 2 pi R / period, the
    line at 0.2 m/s along 30 deg from 0.5 m beside it, the point 3 m away); bad settings refused;
    a run's figure draws its four panels, the pendulum's tilt from the true vertical (on a made-up
    trajectory: no rollout here)."""

    from hoopjax.plants.sphere import plots, scenarios

    t = jnp.asarray(0.0)
    point, line, circle = (scenarios.scenario(name) for name in scenarios.SCENARIOS)
    assert np.linalg.norm(np.asarray(point.x0.p) - np.asarray(point.system.reference(t))) == pytest.approx(
        3.0
    )
    _, line_speed, _ = line.system.reference.derivatives(t)
    np.testing.assert_allclose(
        line_speed, 0.2 * np.asarray([np.cos(np.pi / 6), np.sin(np.pi / 6)]), rtol=1e-6
    )
    assert np.linalg.norm(np.asarray(line.x0.p) - np.asarray(line.system.reference(t))) == pytest.approx(0.5)
    position, speed, _ = circle.system.reference.derivatives(t)
    np.testing.assert_allclose(position, 0.0, atol=1e-7)
    assert float(jnp.linalg.norm(speed)) == pytest.approx(2 * np.pi / 40.0, rel=1e-6)
    assert scenarios.scenario("go_to_point", controller="lqi").system.controller.K.shape == (3, 11)
    for kwargs, message in (
        ({"name": "loop"}, "scenario must be one of go_to_point, straight_line, circle"),
        ({"controller": "mpc"}, "controller must be one of pid, lqi"),
        ({"controller": "lqi", "gains": hj.Gains()}, "the LQI controller has none"),
        ({"plant_scale": 0.0}, "plant scale must be positive"),
        ({"beta_deg": 95.0}, r"\|beta\| must be below 90 degrees"),
    ):
        with pytest.raises(ValueError, match=message):
            scenarios.scenario(**kwargs)
    n = 5
    identity = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    arrays = {"t": np.linspace(0, 1, n), "x": np.linspace(-1.0, 0.0, n), "y": np.zeros(n),
              "x_ref": np.zeros(n), "y_ref": np.zeros(n), "tau": np.ones((n, 3)),
              "q_a": identity}  # fmt: skip
    config = {
        "beta_deg": np.degrees(0.1),
        "psi_deg": np.degrees(0.5),
        "hardware": {"actuator": {"torque_limit": 2.0}},
    }
    fig = plots.draw(arrays, config)
    label = fig.axes[2].get_legend().get_texts()[-1].get_text()
    assert label == "torque limit (command): +-2 N m, each motor"
    # Hanging along -e3 on a 0.1 rad slope is 0.1 rad from the vertical.
    assert len(fig.axes) == 4 and fig.axes[3].lines[0].get_ydata()[0] == pytest.approx(np.degrees(0.1))
    fig.savefig(tmp_path / "run.png")


def test_derivatives_through_the_sphere_s_loop_equal_central_differences():
    """d(ISE)/d(gains) along a direction, by forward-mode autodiff through 1.5 s of the closed loop
    (the PID on a 1.2 x sphere, 10 deg rising along 200 deg, sampled at 100 Hz with a torque limit
    and friction), equals the central difference of the rollouts in float64."""
    import dataclasses

    from hoopjax.core import Friction, Hardware, rollout, sampled
    from hoopjax.plants.sphere import scenarios

    dt, steps = 0.005, 300
    hardware = Hardware(
        actuator=hj.TorqueSource(tau_max=40.0),
        friction=Friction(viscous=0.01, coulomb=0.02, rolling=0.005),
        timing=sampled(100.0, dt),
    )
    sc = scenarios.scenario("go_to_point", psi_deg=200.0, plant_scale=1.2, hardware=hardware)
    system = jax.tree_util.tree_map(lambda v: jnp.asarray(v, jnp.float64), sc.system)
    x0 = jax.tree_util.tree_map(lambda v: jnp.asarray(v, jnp.float64), sc.x0)
    direction = jnp.asarray([1.0, -0.5, 0.25])

    def ise(k):
        gains = hj.Gains(*(k[i] for i in range(3)))
        s = dataclasses.replace(system, controller=dataclasses.replace(system.controller, gains=gains))
        return rollout(s, x0, dt, steps, record=False)[1].ise

    k = jnp.asarray([16.0, 7.0, 4.0])
    value, derivative = jax.jit(lambda k: jax.jvp(ise, (k,), (direction,)))(k)
    h = 1e-5
    f = jax.jit(ise)
    central = (f(k + h * direction) - f(k - h * direction)) / (2 * h)
    assert np.isfinite(float(value)) and abs(float(derivative)) > 1e-3
    assert float(derivative) == pytest.approx(float(central), rel=1e-6)


def test_the_sphere_s_sensor_channels_give_back_its_state_and_its_noise_is_its_own():
    """Reading the channels and rebuilding the state is the identity (the attitude through its
    rotation vector, up to the quaternion's sign, differentiable at the hanging attitude); each
    channel's noise is that channel's standard deviation; estimated velocities are refused."""
    from hoopjax.core import ClosedLoop, fixed_point, sampled, validate_system
    from hoopjax.plants.sphere import Noise, Sphere, SpherePID
    from hoopjax.plants.sphere._plant import from_rotation_vector, rotation_vector
    from hoopjax.sensors import Sensors

    plant = jax.tree_util.tree_map(jnp.float64, Sphere(params=SphereParams()))
    x, _, _, _ = random_states(5, n=1)
    x = jax.tree_util.tree_map(lambda v: v[0], x)._replace(
        q_a=from_rotation_vector(jnp.asarray([0.5, -0.3, 0.2]))
    )
    y = plant.from_channels(*plant.sensor_channels(x), x)
    for name in ("p", "omega_s", "omega_a"):
        np.testing.assert_allclose(getattr(y, name), getattr(x, name), atol=1e-15)
    assert min(np.abs(y.q_a - x.q_a).max(), np.abs(y.q_a + x.q_a).max()) < 1e-15
    identity = jnp.asarray([1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(jax.jacfwd(rotation_vector)(identity)[:, 1:], 2 * np.eye(3))
    np.testing.assert_allclose(jax.jacfwd(from_rotation_vector)(jnp.zeros(3))[1:], 0.5 * np.eye(3))
    sensors = Sensors(noise=Noise(p=0.01, attitude=0.02, omega_s=0.03, omega_a=0.04))
    keys = jax.random.split(jax.random.key(0), 4000)
    state = sensors.init(plant, x)
    measured = jax.vmap(lambda k: sensors.measure(state, plant, x, k, 0.01)[0])(keys)
    assert np.std(measured.p - x.p) == pytest.approx(0.01, rel=0.05)
    assert np.std(measured.omega_s - x.omega_s) == pytest.approx(0.03, rel=0.05)
    assert np.std(measured.omega_a - x.omega_a) == pytest.approx(0.04, rel=0.05)
    turned = jax.vmap(lambda q: rotation_vector(q))(measured.q_a) - rotation_vector(x.q_a)
    assert np.std(turned) == pytest.approx(0.02, rel=0.05)
    system = ClosedLoop(plant=Sphere(), controller=SpherePID(), reference=fixed_point(jnp.zeros(2)))
    estimated = Sensors(velocity="estimated")
    with pytest.raises(ValueError, match="give it measured velocities"):
        validate_system(system.with_hardware(hj.Hardware(sensors=estimated, timing=sampled(100.0, 0.01))))


def test_the_sphere_s_lqi_stays_stable_when_sampled():
    """Every pole of the LQI's linearized loop is slow (the shell's spin at the PID's 7 rad/s),
    so the loop held by a zero-order hold at 50 and 100 Hz stays stable (spectral radius < 1)."""
    from scipy.linalg import expm

    from hoopjax.plants.sphere import lqi
    from hoopjax.plants.sphere._lqi import linearization

    A, B = linearization(SphereParams())
    K = np.asarray(lqi().K)
    assert np.max(np.abs(np.linalg.eigvals(A - B @ K))) < 30.0
    n, m = B.shape
    for rate in (50.0, 100.0):
        block = np.zeros((n + m, n + m))
        block[:n, :n], block[:n, n:] = A, B
        held = expm(block / rate)  # [[Ad, Bd], [0, I]]
        Ad, Bd = held[:n, :n], held[:n, n:]
        assert np.max(np.abs(np.linalg.eigvals(Ad - Bd @ K))) < 1.0, rate


def test_the_closed_form_solves_equal_lapack_s():
    """inverse3, solve3, the coupling block's written-out products and the 6 x 6 block solve
    against numpy's matrix products and LAPACK on random non-symmetric blocks (float64)."""
    from hoopjax.plants.sphere._linalg import Coupling, column_products, inverse3, solve3, solve_blocks

    rng = np.random.default_rng(3)
    for _ in range(5):
        A, X = rng.normal(size=(3, 3)) + 3 * np.eye(3), rng.normal(size=(3, 3))
        b, f, w = rng.normal(size=3), rng.normal(size=6), rng.normal(size=3)
        np.testing.assert_allclose(inverse3(jnp.asarray(A)), np.linalg.inv(A), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(solve3(jnp.asarray(A), jnp.asarray(b)), np.linalg.solve(A, b), rtol=1e-12)
        np.testing.assert_allclose(column_products(A, w, X), A @ np.diag(w) @ X.T, rtol=1e-13, atol=1e-14)
        coupling = Coupling(u=jnp.asarray(rng.normal(size=3)), s=jnp.asarray(rng.normal()))
        M_sa = np.asarray(coupling.matrix())
        np.testing.assert_array_equal(M_sa[:, :2], -float(coupling.s) * np.eye(3)[:, :2])
        np.testing.assert_allclose(coupling.times(X), M_sa @ X, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(coupling.after(X), X @ M_sa.T, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(coupling.transpose_times(b), M_sa.T @ b, rtol=1e-14, atol=1e-15)
        M_ss, M_aa = rng.normal(size=(3, 3)) + 4 * np.eye(3), rng.normal(size=(3, 3)) + 4 * np.eye(3)
        M = np.block([[M_ss, M_sa], [M_sa.T, M_aa]])
        x = jnp.concatenate(solve_blocks(M_ss, coupling, M_aa, jnp.asarray(f[:3]), jnp.asarray(f[3:])))
        np.testing.assert_allclose(x, np.linalg.solve(M, f), rtol=1e-11)


def test_written_out_sums_equal_the_reductions_and_the_sphere_s_loop_compiles_without_library_ones():
    """``hoopjax._small_arrays``' sums, maxima and dot products equal jnp's reductions (NaN
    propagates, a scalar passes through unchanged), and the sphere's closed loop with friction and
    sampled, noisy sensors, compiled under ``vmap`` in float32, holds no YNNPACK fusion: XLA's CPU
    backend ran each reduction over a rollout's 3-vectors as an unfused library call, at half the
    loop's speed (docs/performance.md). Skipped where XLA gives no reduction to YNNPACK."""
    import dataclasses

    from hoopjax._small_arrays import dot, max_of, sum_of
    from hoopjax.core import rollout
    from hoopjax.plants.sphere import examples

    rng = np.random.default_rng(5)
    u, v = jnp.asarray(rng.normal(size=(5, 3))), jnp.asarray(rng.normal(size=3))
    np.testing.assert_allclose(dot(u, v), u @ v, rtol=1e-14)
    np.testing.assert_allclose(sum_of(u), jnp.sum(u), rtol=1e-14)
    assert float(max_of(u)) == float(jnp.max(u))
    assert np.isnan(max_of(jnp.asarray([1.0, np.nan, 2.0]))) and np.isnan(sum_of(jnp.asarray([1.0, np.nan])))
    scalar = jnp.float32(1.5)
    for reduced in (sum_of(scalar), max_of(scalar)):
        assert reduced.dtype == jnp.float32 and reduced.shape == () and float(reduced) == 1.5

    # Compiled, not run. XLA's cost model gives YNNPACK the reductions from about 1,024 rollouts
    # up (with jnp.sum and jnp.dot the loop held 3 such fusions at 1,024, 11 at 2,048 and 4,096).
    n = 4096
    control = jax.jit(lambda x: jnp.sum(x * x, axis=-1)).lower(jnp.zeros((n, 3), jnp.float32))
    if jax.default_backend() != "cpu" or "__ynn_fusion" not in control.compile().as_text():
        pytest.skip("this backend gives no reduction to YNNPACK")
    example = examples.conformance()
    hardware = hj.Hardware(
        sensors=example["sensors"], friction=example["friction"], timing=hj.sampled(100.0, 0.01)
    )
    system = hj.ClosedLoop(
        plant=example["plant"], controller=example["controllers"]["pid"], reference=example["reference"]
    ).with_hardware(hardware)
    system = jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float32), system)
    x0 = jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float32), example["x0"])

    def run(psi):
        turned = dataclasses.replace(system, plant=dataclasses.replace(system.plant, psi=psi))
        return rollout(turned, x0, 0.01, 2)[1].final_abs_error

    program = jax.jit(jax.vmap(run)).lower(jnp.zeros(n, jnp.float32)).compile().as_text()
    assert "__ynn_fusion" not in program
