r"""Equations of motion derived by automatic differentiation of the Lagrangian.

An independent path to :mod:`hoopjax.model.dynamics`: nothing here reuses the
paper's closed form. Generalized coordinates ``q = (theta, theta_a)``; rolling
without slip is holonomic, ``o = -r theta`` (plus a constant). The body
positions in the incline frame are

    hoop centre      x_h = (-r theta, r)
    actuator c.o.m.  x_a = (-r theta + l sin(theta_a), r - l cos(theta_a))

and their velocities are obtained with ``jax.jvp`` of these maps, so

    T = 1/2 m_h |x_h'|^2 + 1/2 I_h theta'^2 + 1/2 m_a |x_a'|^2 + 1/2 I_a theta_a'^2
    V = g (m_h x_h + m_a x_a) . (sin beta, cos beta)

The motor torque ``tau`` acts on the hoop and ``-tau`` on the actuator, so its
virtual work is ``tau (d theta - d theta_a)``; an external torque ``Q`` on the
hoop (rolling resistance) adds ``Q d theta``. A motor rotor geared to the joint
adds ``1/2 j_r (theta' - theta_a')^2`` to T (``j_r = N^2 J_m``). The Euler-Lagrange equations
``M(q) q'' = dL/dq - (d^2 L / dq' dq) q' + Q`` are solved for ``q''``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from hoopjax.plants.hoop._params import PlantParams


def _positions(p: PlantParams, q):
    theta, theta_a = q[0], q[1]
    hoop = jnp.stack([-p.r * theta, p.r])
    actuator = jnp.stack([-p.r * theta + p.l * jnp.sin(theta_a), p.r - p.l * jnp.cos(theta_a)])
    return hoop, actuator


def kinetic_energy(p: PlantParams, q, qdot, rotor_inertia=0.0):
    (hoop, actuator), (v_hoop, v_actuator) = jax.jvp(lambda q_: _positions(p, q_), (q,), (qdot,))
    del hoop, actuator
    return 0.5 * (
        p.m_h * jnp.dot(v_hoop, v_hoop)
        + p.I_h * qdot[0] ** 2
        + p.m_a * jnp.dot(v_actuator, v_actuator)
        + p.I_a * qdot[1] ** 2
        + rotor_inertia * (qdot[0] - qdot[1]) ** 2
    )


def potential_energy(p: PlantParams, q, beta):
    hoop, actuator = _positions(p, q)
    up = jnp.stack([jnp.sin(beta), jnp.cos(beta)])
    return p.g * (p.m_h * jnp.dot(hoop, up) + p.m_a * jnp.dot(actuator, up))


def lagrangian(p: PlantParams, q, qdot, beta, rotor_inertia=0.0):
    return kinetic_energy(p, q, qdot, rotor_inertia) - potential_energy(p, q, beta)


def accelerations(
    p: PlantParams, beta, theta, theta_a, omega, omega_a, tau, hoop_torque=0.0, rotor_inertia=0.0
):
    """(omega_dot, omega_a_dot) from the Euler-Lagrange equations (scalar inputs; vmap for batches)."""
    q = jnp.stack([theta, theta_a])
    qdot = jnp.stack([omega, omega_a])
    L = lambda q_, qd_: lagrangian(p, q_, qd_, beta, rotor_inertia)  # noqa: E731
    mass = jax.hessian(L, argnums=1)(q, qdot)
    dL_dq = jax.grad(L, argnums=0)(q, qdot)
    mixed = jax.jacfwd(jax.grad(L, argnums=1), argnums=0)(q, qdot)
    generalized_force = jnp.stack([tau + hoop_torque, -tau])
    qddot = jnp.linalg.solve(mass, dL_dq - mixed @ qdot + generalized_force)
    return qddot[0], qddot[1]


def energy(p: PlantParams, beta, o, omega, theta_a, omega_a, rotor_inertia=0.0):
    """Total mechanical energy T + V in terms of the hoop-robot state (o = -r theta)."""
    q = jnp.stack([-o / p.r, theta_a])
    qdot = jnp.stack([omega, omega_a])
    return kinetic_energy(p, q, qdot, rotor_inertia) + potential_energy(p, q, beta)
