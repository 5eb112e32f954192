r"""The sphere's constants of the paper's gain conditions (kICond) and (kpCond) (the bounds:
:mod:`hoopjax.core.conditions`; the derivation: docs/sphere.md, "Gain conditions").

The shell's equation splits: its spin about ``e3`` has the constant inertia ``I_s`` and no error
potential (``eta_3 = v_I3 = 0``), so the PID only damps it (``k_d > 0`` suffices), and the rolling
block ``K_r(q_a)`` (the upper 2 x 2 of :func:`.shell_equation`'s ``K``) is the metric the paper's
Lyapunov argument runs in. Its constants generalize the hoop's:

- ``delta = 1 - lambda_min / lambda_max``, the extreme eigenvalues of ``K_r`` over every pendulum
  attitude (the hoop's ``1 - I_min/I_max``);
- ``mu = 1 + k_X sup |A(q_a, w)|``, the supremum over attitudes and unit pendulum rates ``w`` of the
  spectral norm of the connection term ``A = (1/2) K_r^(-1/2) (dK_r/dt) K_r^(-1/2)`` (the hoop's
  ``1 + k_X max |I'/(2 I)|``: in the plane ``A`` is its ``Gamma``);
- ``kappa = 1.5 / mu`` and ``r`` the shell's radius, as for the hoop.

``K_r``'s eigenvalues do not change when the whole pendulum turns about ``e3``, so the attitudes
are ``R_a = R_y(theta) R_z(phi)``: a grid of tilts ``theta`` in [0, pi] and spins ``phi`` about the
pendulum's own axis in [0, pi) (its inertia is symmetric under a half turn), and the rates a set
of directions on the unit sphere that holds the three axes. The extremes lie on the grid (at
tilts 0 and pi/2 and on the axes): a grid four times finer in each angle and sixteen times
more directions gives the same values to 1e-16 (docs/sphere.md).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from hoopjax.core.conditions import DEFAULT_KX, Constants, check_overrides
from hoopjax.core.conditions import Bounds as Bounds
from hoopjax.core.conditions import bounds as bounds
from hoopjax.plants.sphere._params import SphereParams
from hoopjax.plants.sphere._plant import Sphere
from hoopjax.plants.sphere._shell import shell_equation, shell_equation_rate

#: Grid of the attitudes: tilts in [0, pi] and spins in [0, pi) (both ends of the tilt included).
TILTS, SPINS = 91, 36
#: Directions of the pendulum's rate (a Fibonacci half-sphere with the three axes added).
DIRECTIONS = 128


def attitude(theta, phi):
    """The quaternion of ``R_y(theta) R_z(phi)`` (scalar first)."""
    qy = jnp.stack([jnp.cos(theta / 2), 0.0 * theta, jnp.sin(theta / 2), 0.0 * theta])
    qz = jnp.stack([jnp.cos(phi / 2), 0.0 * phi, 0.0 * phi, jnp.sin(phi / 2)])
    w1, v1 = qy[0], qy[1:]
    w2, v2 = qz[0], qz[1:]
    return jnp.concatenate([jnp.stack([w1 * w2 - jnp.dot(v1, v2)]), w1 * v2 + w2 * v1 + jnp.cross(v1, v2)])


def directions(n: int = DIRECTIONS) -> np.ndarray:
    """``n`` unit vectors on the upper half-sphere (Fibonacci) and the three axes (``w`` and ``-w``
    give the same norm)."""
    k = np.arange(n) + 0.5
    z = k / n
    phi = np.pi * (1 + 5**0.5) * k
    s = np.sqrt(1 - z**2)
    return np.concatenate([np.stack([s * np.cos(phi), s * np.sin(phi), z], 1), np.eye(3)])


def rolling_inertia(p: SphereParams, q_a):
    """``K_r``, the rolling block of the shell's inertia with the pendulum's reaction (kg m^2)."""
    return shell_equation(p, q_a, jnp.zeros(3, q_a.dtype))[0][:2, :2]


def _at_attitude(p: SphereParams, q_a, ws):
    """(eigenvalues of K_r, the largest spectral norm of A over the rate directions ``ws``).

    ``dK_r/dt`` is linear in the rate: one derivative per axis, then ``A(w) = sum_j w_j A_j``."""
    K = rolling_inertia(p, q_a)
    lam, V = jnp.linalg.eigh(K)
    inv_sqrt = V @ jnp.diag(lam**-0.5) @ V.T

    def along(axis):  # dK_r along the pendulum turning about ``axis``
        return shell_equation_rate(p, q_a, jnp.zeros(3, q_a.dtype), rate=axis)[3][:2, :2]

    A_axes = 0.5 * inv_sqrt @ jax.vmap(along)(jnp.eye(3, dtype=q_a.dtype)) @ inv_sqrt
    A = jnp.einsum("dj,jkl->dkl", ws, A_axes)
    # The spectral norm of a symmetric 2 x 2 [[a, b], [b, c]]: |a + c|/2 + sqrt(((a - c)/2)^2 + b^2).
    a, b, c = A[:, 0, 0], A[:, 0, 1], A[:, 1, 1]
    return lam, jnp.max(jnp.abs(a + c) / 2 + jnp.sqrt(((a - c) / 2) ** 2 + b**2))


@functools.partial(jax.jit, static_argnames=("tilts", "spins", "n_directions"))
def metric_extremes(p: SphereParams, tilts: int = TILTS, spins: int = SPINS, n_directions: int = DIRECTIONS):
    """``(lambda_min, lambda_max, sup |A|)`` over the grid of attitudes and rate directions."""
    dtype = jnp.result_type(p.m_s, jnp.float32)
    theta = jnp.linspace(0.0, jnp.pi, tilts, dtype=dtype)
    phi = jnp.arange(spins, dtype=dtype) * (jnp.pi / spins)
    grid_theta, grid_phi = (a.ravel() for a in jnp.meshgrid(theta, phi, indexing="ij"))
    q = jax.vmap(attitude)(grid_theta, grid_phi)
    ws = jnp.asarray(directions(n_directions), dtype)
    lam, norms = jax.vmap(lambda qa: _at_attitude(p, qa, ws))(q)
    return jnp.min(lam), jnp.max(lam), jnp.max(norms)


def default_constants(
    nominal: SphereParams, *, kx=DEFAULT_KX, delta=None, mu=None, kappa=None, r=None
) -> Constants:
    """The constants derived from ``nominal`` (module docstring); any of them can be overridden.

    ``kappa`` defaults to 1.5/mu with the (possibly overridden) mu. Concrete values are checked
    as for the hoop: a valid sphere, ``kx``, ``mu``, ``kappa``, ``r`` positive and finite,
    ``delta`` in [0, 1) (ValueError).
    """
    Sphere(params=nominal).validate("nominal")
    check_overrides(kx=kx, delta=delta, mu=mu, kappa=kappa, r=r)
    if delta is None or mu is None:
        lam_min, lam_max, connection = metric_extremes(nominal)
        if delta is None:
            delta = 1.0 - lam_min / lam_max
        if mu is None:
            mu = 1.0 + kx * connection
    if kappa is None:
        kappa = 1.5 / mu
    if r is None:
        r = nominal.r
    return Constants(delta=jnp.asarray(delta), mu=jnp.asarray(mu), kappa=jnp.asarray(kappa), r=jnp.asarray(r))
