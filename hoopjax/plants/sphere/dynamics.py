r"""The spherical robot's equations of motion, by Newton-Euler with the forces eliminated.

Frames and conventions (docs/sphere.md): the plane frame has ``e1, e2`` in the incline and
``e3`` its unit normal, up. Gravity is

.. math:: \mathbf g = -g\,\big(\sin\beta\,(\cos\psi\,e_1 + \sin\psi\,e_2) + \cos\beta\,e_3\big),

so the plane rises with slope :math:`\beta` along the direction :math:`\psi`. The shell's centre
``c = (x, y, r)`` rolls without slipping, :math:`\dot c = r\,\omega_s \times e_3`; the pendulum's
centre of mass is at ``c - l b3`` with ``b3 = R_a e3``. Angular velocities ``omega_s``,
``omega_a`` and the motor torque ``tau`` are plane-frame vectors; ``+tau`` acts on the pendulum and
``-tau`` on the shell. Attitudes are unit quaternions (scalar first, plane <- body), with
:math:`\dot q = \tfrac12\,(0, \omega) \otimes q`.

With the pendulum's force on the shell's joint and the contact force eliminated, the shell's
angular momentum about its centre and the pendulum's about its centre of mass give

.. math::

    M \begin{pmatrix}\dot\omega_s\\ \dot\omega_a\end{pmatrix} = f,\qquad
    M = \begin{pmatrix} I_s\mathbb 1 - m r^2 [e_3]_\times^2 & m_a r l\,[e_3]_\times[b_3]_\times\\
        m_a r l\,[b_3]_\times[e_3]_\times & J - m_a l^2 [b_3]_\times^2 \end{pmatrix}

with :math:`m = m_s + m_a`, :math:`J = R_a\,\mathrm{diag}(J_1, J_2, J_3)\,R_a^T`, an external
torque :math:`\tau_{ext}` on the shell (rolling resistance; zero without friction) and

.. math::

    f_s &= -\tau + \tau_{ext}
           + r\,e_3 \times \big(m\,\mathbf g + m_a l\,\omega_a \times (\omega_a \times b_3)\big),\\
    f_a &= \tau - \omega_a \times J\omega_a - m_a l\, b_3 \times \mathbf g
           - m_a l^2\,(b_3 \times \omega_a)(\omega_a \cdot b_3).

:mod:`.lagrangian` derives the same accelerations by the Lagrange-d'Alembert principle
(autodiff of the kinetic energy, the rolling constraint by a multiplier); the tests hold them
equal to 1e-12, conserve energy without torque and check the power balance
:math:`\dot E = \tau\cdot(\omega_a - \omega_s)`; confined to the e1-e3 plane the model is the hoop's.
The functions take one state (vmap them for a batch).
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from hoopjax._small_arrays import dot
from hoopjax.plants.sphere._linalg import Coupling, column_products, solve_blocks
from hoopjax.plants.sphere._params import SphereParams

E3 = (0.0, 0.0, 1.0)


class SphereState(NamedTuple):
    """The plant's state: the shell centre's position in the plane (m), the shell's and the
    pendulum's attitudes (unit quaternions, scalar first, plane <- body) and angular velocities
    (rad/s, plane frame)."""

    p: jnp.ndarray  #: (2,) m
    q_s: jnp.ndarray  #: (4,)
    q_a: jnp.ndarray  #: (4,)
    omega_s: jnp.ndarray  #: (3,) rad/s
    omega_a: jnp.ndarray  #: (3,) rad/s


def hat(v):
    """The cross-product matrix: ``hat(v) @ w == cross(v, w)``."""
    z = jnp.zeros_like(v[..., 0])
    return jnp.stack(
        [
            jnp.stack([z, -v[..., 2], v[..., 1]], -1),
            jnp.stack([v[..., 2], z, -v[..., 0]], -1),
            jnp.stack([-v[..., 1], v[..., 0], z], -1),
        ],
        -2,
    )


def rotation(q):
    """The rotation matrix (plane <- body) of the unit quaternion ``q = (w, x, y, z)``."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return jnp.stack(
        [
            jnp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            jnp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            jnp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def quaternion_rate(q, omega):
    r""":math:`\dot q = \tfrac12 (0, \omega) \otimes q` for the plane-frame angular velocity ``omega``."""
    w, v = q[..., :1], q[..., 1:]
    scalar = -dot(omega, v)[..., None]
    return 0.5 * jnp.concatenate([scalar, w * omega + jnp.cross(omega, v)], -1)


def gravity(p: SphereParams, beta, psi):
    """The gravity vector in the plane frame (m/s^2)."""
    s = jnp.sin(beta)
    return -p.g * jnp.stack([s * jnp.cos(psi), s * jnp.sin(psi), jnp.cos(beta)])


def pendulum_inertia(p: SphereParams, R_a):
    """The pendulum's inertia about its centre of mass in the plane frame (kg m^2):
    ``R_a diag(J) R_a^T``, the sum of ``J_k r_k r_k^T`` over the columns ``r_k`` of ``R_a``."""
    return column_products(R_a, principal_inertias(p), R_a)


def principal_inertias(p: SphereParams):
    """``(J_1, J_2, J_3)`` as an array (kg m^2)."""
    return jnp.stack([p.J_1, p.J_2, p.J_3])


def shell_velocity(p: SphereParams, omega_s):
    """The rolling shell's centre velocity ``r omega_s x e3`` (its first two components, m/s)."""
    return p.r * jnp.stack([omega_s[1], -omega_s[0]])


def shell_block(p: SphereParams, dtype):
    """``M_ss = I_s 1 - m r^2 [e3]x^2 = diag(I_s + m r^2, I_s + m r^2, I_s)``, ``m = m_s + m_a``."""
    m_r2 = (p.m_s + p.m_a) * p.r**2
    spin = p.I_s + 0.0 * m_r2  # the shape of the other two when only a mass is batched
    return jnp.diag(jnp.stack([p.I_s + m_r2, p.I_s + m_r2, spin]).astype(dtype))


def pendulum_blocks(p: SphereParams, R_a):
    """``(M_sa, M_aa)`` of :func:`mass_matrix` at the pendulum's attitude ``R_a`` (``M_as = M_sa^T``):
    ``M_sa = m_a r l [e3]x [b3]x = m_a r l (b3 e3^T - b3_3 1)`` (a :class:`~._linalg.Coupling`) and
    ``M_aa = J - m_a l^2 [b3]x^2 = J + m_a l^2 (|b3|^2 1 - b3 b3^T)``."""
    b3 = R_a[:, 2]
    eye = jnp.eye(3, dtype=b3.dtype)
    M_aa = pendulum_inertia(p, R_a) + p.m_a * p.l**2 * (dot(b3, b3) * eye - jnp.outer(b3, b3))
    return coupling_block(p, b3), M_aa


def coupling_block(p: SphereParams, b3) -> Coupling:
    """``M_sa = m_a r l (b3 e3^T - b3_3 1)`` as a :class:`~._linalg.Coupling` ``u e3^T - s 1``;
    linear in ``b3`` (so its rate is the same map of b3's)."""
    u = p.m_a * p.r * p.l * b3
    return Coupling(u=u, s=u[2])


def blocks(p: SphereParams, R_a, reflected_inertia=None):
    """``(M_ss, M_sa, M_aa)`` of :func:`mass_matrix` (``M_as = M_sa^T``) at the pendulum's attitude
    ``R_a``: :func:`shell_block` and :func:`pendulum_blocks` (``M_sa`` a :class:`~._linalg.Coupling`),
    and with the geared rotors' ``reflected_inertia`` ``j_r`` (kg m^2) their share
    ``[[D, -D], [-D, D]]``, ``D = j_r 1``, from
    their energy ``1/2 j_r |omega_a - omega_s|^2`` (``j_r = n^2 J_m`` of one motor, each of the
    three on an orthonormal triad of axes seeing its component of the relative rate;
    docs/sphere.md)."""
    M_sa, M_aa = pendulum_blocks(p, R_a)
    M_ss = shell_block(p, M_aa.dtype)
    if reflected_inertia is None:
        return M_ss, M_sa, M_aa
    if jnp.ndim(reflected_inertia) != 0:  # Coupling's s is a scalar: the three motors alike
        raise ValueError(f"reflected_inertia must be a scalar, got shape {jnp.shape(reflected_inertia)}")
    D = reflected_inertia * jnp.eye(3, dtype=M_aa.dtype)
    return M_ss + D, M_sa._replace(s=M_sa.s + reflected_inertia), M_aa + D


def mass_matrix(p: SphereParams, q_a, reflected_inertia=None):
    """M of the module's equations (6 x 6, symmetric positive definite), from its :func:`blocks`."""
    M_ss, M_sa, M_aa = blocks(p, rotation(q_a), reflected_inertia)
    M_sa = M_sa.matrix()
    return jnp.block([[M_ss, M_sa], [M_sa.T, M_aa]])


def forces(p: SphereParams, R_a, omega_a, tau, beta, psi):
    """``(f_s, f_a)`` of the module's equations, the pendulum at ``R_a`` turning at ``omega_a``:
    the motor torque, gravity and the velocity terms."""
    b3 = R_a[:, 2]
    e3 = jnp.asarray(E3, b3.dtype)
    g = gravity(p, beta, psi)
    w = omega_a
    centripetal = jnp.cross(w, jnp.cross(w, b3))
    f_s = -tau + p.r * jnp.cross(e3, (p.m_s + p.m_a) * g + p.m_a * p.l * centripetal)
    J = pendulum_inertia(p, R_a)
    f_a = (
        tau
        - jnp.cross(w, J @ w)
        - p.m_a * p.l * jnp.cross(b3, g)
        - p.m_a * p.l**2 * jnp.cross(b3, w) * dot(w, b3)
    )
    return f_s, f_a


def generalized_forces(p: SphereParams, x: SphereState, tau, beta, psi):
    """f of the module's equations (:func:`forces`, the shell's three then the pendulum's)."""
    return jnp.concatenate(forces(p, rotation(x.q_a), x.omega_a, tau, beta, psi))


def accelerations(p: SphereParams, x: SphereState, tau, beta, psi, shell_torque=None, reflected_inertia=None):
    """(d omega_s/dt, d omega_a/dt) (rad/s^2) under the motor torque ``tau`` (N m, plane frame),
    by the blocks of M (:func:`mass_matrix`) and the Schur complement of the pendulum's.

    ``shell_torque`` (N m, plane frame): an external torque on the shell about its centre (rolling
    resistance), added to ``f_s``. ``reflected_inertia``: the geared rotors' (:func:`blocks`,
    and their momentum's gyroscopic terms ``-+ j_r omega_s x omega_a``).
    """
    R_a = rotation(x.q_a)
    f_s, f_a = forces(p, R_a, x.omega_a, tau, beta, psi)
    if shell_torque is not None:
        f_s = f_s + shell_torque
    if reflected_inertia is not None:
        # The rotors' momentum +-j_r w (w = omega_a - omega_s) turns with each body:
        # omega_s x (-j_r w) on the shell, omega_a x (j_r w) on the pendulum, both +-j_r omega_s x omega_a.
        gyroscopic = reflected_inertia * jnp.cross(x.omega_s, x.omega_a)
        f_s, f_a = f_s - gyroscopic, f_a + gyroscopic
    M_ss, M_sa, M_aa = blocks(p, R_a, reflected_inertia)
    return solve_blocks(M_ss, M_sa, M_aa, f_s, f_a)


def vector_field(
    p: SphereParams, x: SphereState, tau, beta, psi, shell_torque=None, reflected_inertia=None
) -> SphereState:
    """dx/dt of the state (with an external torque on the shell and the rotors as in
    :func:`accelerations`)."""
    domega_s, domega_a = accelerations(p, x, tau, beta, psi, shell_torque, reflected_inertia)
    return SphereState(
        p=shell_velocity(p, x.omega_s),
        q_s=quaternion_rate(x.q_s, x.omega_s),
        q_a=quaternion_rate(x.q_a, x.omega_a),
        omega_s=domega_s,
        omega_a=domega_a,
    )


def energy(p: SphereParams, x: SphereState, beta, psi, reflected_inertia=None):
    """Kinetic plus potential energy (J), the geared rotors' ``1/2 j_r |omega_a - omega_s|^2`` with
    ``reflected_inertia``; the potential is zero with both centres at the plane's origin."""
    R_a = rotation(x.q_a)
    b3 = R_a[:, 2]
    v_c = jnp.concatenate([shell_velocity(p, x.omega_s), jnp.zeros_like(x.p[:1])])
    v_a = v_c - p.l * jnp.cross(x.omega_a, b3)
    kinetic = 0.5 * (
        p.m_s * jnp.dot(v_c, v_c)
        + p.I_s * jnp.dot(x.omega_s, x.omega_s)
        + p.m_a * jnp.dot(v_a, v_a)
        + jnp.dot(x.omega_a, pendulum_inertia(p, R_a) @ x.omega_a)
    )
    if reflected_inertia is not None:
        w = x.omega_a - x.omega_s
        kinetic = kinetic + 0.5 * reflected_inertia * jnp.dot(w, w)
    c = jnp.concatenate([x.p, jnp.broadcast_to(jnp.asarray(p.r, x.p.dtype), (1,))])
    g = gravity(p, beta, psi)
    potential = -(p.m_s * jnp.dot(g, c) + p.m_a * jnp.dot(g, c - p.l * b3))
    return kinetic + potential
