r"""The spherical robot's accelerations by the Lagrange-d'Alembert principle, by autodiff.

An independent path to :mod:`.dynamics`: no force of contact or joint appears, and nothing of
the closed form is reused. The configuration is charted about the current one by
``q = (x, y, phi_s, phi_a)``, the attitudes being ``R = cay(phi) R_0`` with the Cayley map
:math:`\mathrm{cay}(\varphi) = (\mathbb 1 - \tfrac12[\varphi]_\times)^{-1}
(\mathbb 1 + \tfrac12[\varphi]_\times)` (smooth, the identity at 0). The plane-frame angular
velocities follow from the chart,
:math:`[\omega]_\times = \dot R R^T` (a ``jax.jvp``), and

.. math::

    T &= \tfrac12 m_s |\dot c|^2 + \tfrac12 I_s |\omega_s|^2 + \tfrac12 m_a |\dot a|^2
         + \tfrac12\,\omega_a \cdot R_a J R_a^T \omega_a
         + \tfrac12\,j_r |\omega_a - \omega_s|^2,\qquad
    V = -\mathbf g \cdot (m_s c + m_a a),

with ``c = (x, y, r)``, ``a = c - l R_a e3`` (their velocities by ``jax.jvp``), ``j_r`` the geared
rotors' reflected inertia (0 without a DC motor) and gravity
built here on its own (the vertical turned by the incline). Rolling without
slip, :math:`\dot x = r\,\omega_{s,y}`, :math:`\dot y = -r\,\omega_{s,x}`, is the nonholonomic
constraint ``A(q) qdot = 0``, enforced by a multiplier; the motor's virtual work is
:math:`\tau\cdot(\delta\theta_a - \delta\theta_s)`, plus :math:`\tau_{ext}\cdot\delta\theta_s` of an
external torque on the shell. The equations

.. math::

    M\ddot q - A^T\lambda = \partial_q L - (\partial_{\dot q}\partial_q L)\,\dot q + Q,\qquad
    A\ddot q = -\dot A\dot q

are solved at ``q = (x, y, 0, 0)``, and :math:`\dot\omega` is the chart's angular velocity
differentiated along the solution.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from hoopjax.plants.sphere._params import SphereParams
from hoopjax.plants.sphere.dynamics import E3, SphereState, hat, rotation


def _gravity(p: SphereParams, beta, psi):
    """Gravity built on its own: ``-g`` times the vertical, which is ``e3`` turned by ``beta``
    about the in-plane axis across the rising direction ``psi`` (a matrix exponential)."""
    axis = jnp.stack([-jnp.sin(psi), jnp.cos(psi), jnp.zeros_like(psi)])
    return -p.g * jax.scipy.linalg.expm(hat(beta * axis)) @ jnp.asarray(E3, axis.dtype)


def _cayley(phi):
    half = 0.5 * hat(phi)
    eye = jnp.eye(3, dtype=phi.dtype)
    return jnp.linalg.solve(eye - half, eye + half)


def _vee(W):
    return jnp.stack([W[2, 1], W[0, 2], W[1, 0]])


def _chart(x: SphereState):
    """The maps of the chart about ``x``: (attitudes, angular velocities) of (q, qdot)."""
    R_s0, R_a0 = rotation(x.q_s), rotation(x.q_a)

    def attitudes(q):
        return _cayley(q[2:5]) @ R_s0, _cayley(q[5:8]) @ R_a0

    def angular_velocities(q, qdot):
        (R_s, R_a), (dR_s, dR_a) = jax.jvp(attitudes, (q,), (qdot,))
        return _vee(dR_s @ R_s.T), _vee(dR_a @ R_a.T)

    return attitudes, angular_velocities


def _lagrangian_terms(p: SphereParams, x: SphereState, tau, beta, psi, shell_torque, reflected_inertia=None):
    attitudes, angular_velocities = _chart(x)
    e3 = jnp.asarray(E3, x.p.dtype)
    g = _gravity(p, beta, psi)
    J_body = jnp.diag(jnp.stack([p.J_1, p.J_2, p.J_3]))

    def centres(q):
        c = jnp.concatenate([q[:2], jnp.broadcast_to(jnp.asarray(p.r, q.dtype), (1,))])
        return c, c - p.l * attitudes(q)[1] @ e3

    def lagrangian(q, qdot):
        (_, _), (v_c, v_a) = jax.jvp(centres, (q,), (qdot,))
        omega_s, omega_a = angular_velocities(q, qdot)
        R_a = attitudes(q)[1]
        kinetic = 0.5 * (
            p.m_s * jnp.dot(v_c, v_c)
            + p.I_s * jnp.dot(omega_s, omega_s)
            + p.m_a * jnp.dot(v_a, v_a)
            + jnp.dot(omega_a, R_a @ J_body @ R_a.T @ omega_a)
        )
        if reflected_inertia is not None:
            kinetic = kinetic + 0.5 * reflected_inertia * jnp.dot(omega_a - omega_s, omega_a - omega_s)
        c, a = centres(q)
        return kinetic + jnp.dot(g, p.m_s * c + p.m_a * a)

    def constraint(q, qdot):
        omega_s, _ = angular_velocities(q, qdot)
        return jnp.stack([qdot[0] - p.r * omega_s[1], qdot[1] + p.r * omega_s[0]])

    def motor_power(q, qdot):  # the power of the internal torque and of an external one on the shell
        omega_s, omega_a = angular_velocities(q, qdot)
        power = jnp.dot(tau, omega_a - omega_s)
        return power if shell_torque is None else power + jnp.dot(shell_torque, omega_s)

    return lagrangian, constraint, motor_power, angular_velocities


def accelerations(p: SphereParams, x: SphereState, tau, beta, psi, shell_torque=None, reflected_inertia=None):
    """(d omega_s/dt, d omega_a/dt) by Lagrange-d'Alembert (the module's equations), with an
    external torque on the shell (as in :func:`hoopjax.plants.sphere.dynamics.accelerations`) in
    the virtual work and the geared rotors' ``reflected_inertia`` in the kinetic energy."""
    lagrangian, constraint, motor_power, angular_velocities = _lagrangian_terms(
        p, x, tau, beta, psi, shell_torque, reflected_inertia
    )
    dtype = x.p.dtype
    q = jnp.concatenate([x.p, jnp.zeros(6, dtype)])
    # At the chart's origin the angular velocities are the chart's rates (cay'(0) = hat), and
    # the centre's rates follow from rolling.
    r_omega = p.r * x.omega_s
    qdot = jnp.concatenate([jnp.stack([r_omega[1], -r_omega[0]]), x.omega_s, x.omega_a])
    M = jax.hessian(lagrangian, argnums=1)(q, qdot)
    dL_dq = jax.grad(lagrangian, argnums=0)(q, qdot)
    mixed = jax.jacfwd(jax.grad(lagrangian, argnums=1), argnums=0)(q, qdot)
    Q = jax.grad(motor_power, argnums=1)(q, qdot)
    A = jax.jacfwd(constraint, argnums=1)(q, qdot)
    A_dot_qdot = jax.jacfwd(constraint, argnums=0)(q, qdot) @ qdot
    n, k = q.shape[0], A.shape[0]
    kkt = jnp.block([[M, -A.T], [A, jnp.zeros((k, k), dtype)]])
    rhs = jnp.concatenate([dL_dq - mixed @ qdot + Q, -A_dot_qdot])
    qddot = jnp.linalg.solve(kkt, rhs)[:n]
    # d omega / dt along the solution: the chart's angular velocity differentiated in time.
    (_, _), (domega_s, domega_a) = jax.jvp(angular_velocities, (q, qdot), (qdot, qddot))
    return domega_s, domega_a
