r"""The shell's equation of motion with the pendulum's acceleration eliminated, and the maps between
the shell's velocity and its centre's (docs/sphere.md, "The controller").

Solving the pendulum's rows of :mod:`.dynamics`' ``M (omega_s', omega_a') = f`` for ``omega_a'``:

.. math:: K\,\dot\omega_s = h - B\,\tau,\qquad
          K = M_{ss} - M_{sa}M_{aa}^{-1}M_{as},\quad B = \mathbb 1 + M_{sa}M_{aa}^{-1},\quad
          h = f_s^0 - M_{sa}M_{aa}^{-1} f_a^0,

with ``f^0`` the forces at ``tau = 0``. ``K`` and ``B`` depend on the pendulum's attitude only,
``h`` on it, its rate and gravity. ``K``'s third row and column are ``(0, 0, I_s)`` (the spin is
decoupled; tested). ``B`` is invertible while the pendulum's inertia about the joint exceeds the
coupling, ``min(J_1, J_2) + m_a l^2 > m_a r l`` (in the plane ``B_22`` is the hoop's input map);
:meth:`.Sphere.validate` warns otherwise.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from hoopjax.plants.sphere import dynamics
from hoopjax.plants.sphere._linalg import inverse3
from hoopjax.plants.sphere._params import SphereParams
from hoopjax.plants.sphere.dynamics import SphereState


def shell_equation(p: SphereParams, q_a, omega_a, beta=0.0, psi=0.0):
    """``(K, B, h)`` of the shell's equation ``K omega_s' = h - B tau`` (module docstring)."""
    M = dynamics.mass_matrix(p, q_a)
    zero = jnp.zeros(3, M.dtype)
    identity = jnp.asarray([1.0, 0.0, 0.0, 0.0], M.dtype)  # the shell's attitude enters nothing here
    x = SphereState(p=zero[:2], q_s=identity, q_a=q_a, omega_s=zero, omega_a=omega_a)
    f = dynamics.generalized_forces(p, x, zero, beta, psi)
    M_ss, M_sa, M_as, M_aa = M[:3, :3], M[:3, 3:], M[3:, :3], M[3:, 3:]
    coupling = M_sa @ inverse3(M_aa)
    K = M_ss - coupling @ M_as
    B = jnp.eye(3, dtype=M.dtype) + coupling
    h = f[:3] - coupling @ f[3:]
    return K, B, h


def shell_equation_rate(p: SphereParams, q_a, omega_a, rate=None):
    """``((K, B, h), (dK, dB, dh))``: the shell's equation and its derivative along the pendulum
    turning at ``rate`` (default ``omega_a``: ``dK`` is then ``dK/dt``), by forward-mode autodiff."""
    rate = omega_a if rate is None else rate
    return jax.jvp(lambda q: shell_equation(p, q, omega_a), (q_a,), (dynamics.quaternion_rate(q_a, rate),))


def rolling_velocity(r, p_dot):
    """The shell's angular velocity that rolls its centre at ``p_dot`` without spin (rad/s)."""
    return jnp.stack([-p_dot[1], p_dot[0], jnp.zeros_like(p_dot[0])]) / r


def pullback(e):
    """``eta = (-e_2, e_1, 0)``: the position error as a shell velocity, the pullback of the gradient
    of ``|e|^2/2`` divided by ``r`` (the hoop's ``eta_e = -o_e``): ``r (eta_2, -eta_1) = r e``."""
    return jnp.stack([-e[1], e[0], jnp.zeros_like(e[0])])
