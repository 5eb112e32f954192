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

import jax.numpy as jnp

from hoopjax._small_arrays import dot
from hoopjax.plants.sphere import dynamics
from hoopjax.plants.sphere._linalg import column_products, inverse3
from hoopjax.plants.sphere._params import SphereParams


def shell_equation(p: SphereParams, q_a, omega_a, beta=0.0, psi=0.0):
    """``(K, B, h)`` of the shell's equation ``K omega_s' = h - B tau`` (module docstring)."""
    K, B, h, _ = shell_equation_rate(p, q_a, omega_a, beta=beta, psi=psi)
    return K, B, h


def shell_equation_rate(p: SphereParams, q_a, omega_a, rate=None, beta=0.0, psi=0.0):
    r"""``(K, B, h, dK)``: the shell's equation and the derivative of ``K`` along the pendulum
    turning at ``rate`` (plane frame; default ``omega_a``, when ``dK`` is ``dK/dt``), in closed form.

    The quaternion turning as :math:`\dot q = \tfrac12 (0, w) \otimes q` keeps its norm, and
    :func:`.dynamics.rotation`'s polynomial is :math:`R(q) = (1 - |q|^2)\,1 + |q|^2 R(q/|q|)`, so
    :math:`\dot R_a = [w]_\times R_a - (1 - |q|^2)[w]_\times` (RK4's stages leave the unit sphere by
    O(dt^2): the derivative is the polynomial's there too, as the integrator needs). Then
    :math:`\dot b_3` is its third column, :math:`\dot J = \dot R_a D R_a^T + R_a D \dot R_a^T`, and
    with :math:`C = M_{sa}M_{aa}^{-1}` (:func:`.dynamics.pendulum_blocks`),
    :math:`\dot C = (\dot M_{sa} - C\dot M_{aa})M_{aa}^{-1}` and
    :math:`\dot K = -(\dot C M_{sa}^T + C\dot M_{sa}^T)`. The tests hold it to forward-mode
    autodiff of ``K``. Products with ``M_sa`` and ``J`` are written out by their structure
    (:class:`._linalg.Coupling`, :func:`._linalg.column_products`); two 3 x 3 products remain.
    """
    rate = omega_a if rate is None else rate
    R_a = dynamics.rotation(q_a)
    M_sa, M_aa = dynamics.pendulum_blocks(p, R_a)
    W = inverse3(M_aa)
    coupling = M_sa.times(W)
    K = dynamics.shell_block(p, M_aa.dtype) - M_sa.after(coupling)
    B = jnp.eye(3, dtype=M_aa.dtype) + coupling
    f_s, f_a = dynamics.forces(p, R_a, omega_a, jnp.zeros(3, M_aa.dtype), beta, psi)
    h = f_s - coupling @ f_a
    # The derivative along the turn: R_a's, then the blocks'.
    turn = jnp.cross(rate[:, None], R_a, axisa=0, axisb=0, axisc=0)  # [rate]x R_a, by columns
    dR_a = turn - (1.0 - dot(q_a, q_a)) * dynamics.hat(rate)
    b3, db3 = R_a[:, 2], dR_a[:, 2]
    eye = jnp.eye(3, dtype=b3.dtype)
    half = column_products(dR_a, dynamics.principal_inertias(p), R_a)
    dM_sa = dynamics.coupling_block(p, db3)
    spread = 2.0 * dot(b3, db3) * eye - jnp.outer(db3, b3) - jnp.outer(b3, db3)
    dM_aa = half + half.T + p.m_a * p.l**2 * spread
    dcoupling = dM_sa.times(W) - (coupling @ dM_aa) @ W
    return K, B, h, -(M_sa.after(dcoupling) + dM_sa.after(coupling))


def rolling_velocity(r, p_dot):
    """The shell's angular velocity that rolls its centre at ``p_dot`` without spin (rad/s)."""
    return jnp.stack([-p_dot[1], p_dot[0], jnp.zeros_like(p_dot[0])]) / r


def pullback(e):
    """``eta = (-e_2, e_1, 0)``: the position error as a shell velocity, the pullback of the gradient
    of ``|e|^2/2`` divided by ``r`` (the hoop's ``eta_e = -o_e``): ``r (eta_2, -eta_1) = r e``."""
    return jnp.stack([-e[1], e[0], jnp.zeros_like(e[0])])
