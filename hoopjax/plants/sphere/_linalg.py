r"""Small dense solves in closed form: what the sphere's equations and controller solve, 3 x 3 and
6 x 6 by its 3 x 3 blocks, as elementwise arithmetic that XLA fuses under ``vmap`` (a batched LAPACK
call per rollout step ran the sphere's loop at about a fifth of a hand-written kernel's speed;
docs/performance.md).

``inverse3`` is the adjugate over the determinant; :func:`solve_blocks` eliminates the second
block (the pendulum's) through its Schur complement,

.. math:: S = M_{ss} - M_{sa}M_{aa}^{-1}M_{sa}^T,\quad
          x_s = S^{-1}(f_s - M_{sa}M_{aa}^{-1}f_a),\quad x_a = M_{aa}^{-1}(f_a - M_{sa}^T x_s),

exact for any invertible ``M`` whose block ``M_aa`` is invertible (the sphere's mass matrix is
symmetric positive definite, so both are). The sphere's coupling block has the form
``M_sa = u e3^T - s 1`` (:class:`Coupling`), so its products are outer products and scalings: a
3 x 3 matrix product under ``vmap`` is a batched ``dot``, a call of its own on XLA's CPU backend.
All are differentiable.
"""

from __future__ import annotations

import functools
import operator
from typing import NamedTuple

import jax.numpy as jnp

from hoopjax._small_arrays import dot


class Coupling(NamedTuple):
    """A 3 x 3 block ``u e3^T - s 1`` (``u`` a 3-vector, ``s`` a scalar): the sphere's ``M_sa``
    (:func:`.dynamics.coupling_block`), with its products written out."""

    u: jnp.ndarray
    s: jnp.ndarray

    def matrix(self):
        """The block as a 3 x 3 array."""
        eye = jnp.eye(3, dtype=self.u.dtype)
        return jnp.outer(self.u, eye[2]) - self.s * eye

    def times(self, X):
        """``M_sa X`` for a 3 x 3 ``X``: ``u X[2, :] - s X``."""
        return jnp.outer(self.u, X[2]) - self.s * X

    def after(self, X):
        """``X M_sa^T`` for a 3 x 3 ``X``: ``X[:, 2] u^T - s X``."""
        return jnp.outer(X[:, 2], self.u) - self.s * X

    def transpose_times(self, x):
        """``M_sa^T x`` for a 3-vector ``x``: ``e3 (u . x) - s x``."""
        return jnp.asarray((0.0, 0.0, 1.0), x.dtype) * dot(self.u, x) - self.s * x


def column_products(A, w, B):
    """``A diag(w) B^T = sum_k w_k a_k b_k^T`` over the columns ``a_k``, ``b_k`` of 3 x 3 ``A``,
    ``B``: outer products, not a matrix product."""
    return functools.reduce(operator.add, [w[k] * jnp.outer(A[:, k], B[:, k]) for k in range(3)])


def inverse3(A):
    """The inverse of the 3 x 3 matrix ``A`` (trailing axes), by its adjugate."""
    a, b, c = A[..., 0, 0], A[..., 0, 1], A[..., 0, 2]
    d, e, f = A[..., 1, 0], A[..., 1, 1], A[..., 1, 2]
    g, h, i = A[..., 2, 0], A[..., 2, 1], A[..., 2, 2]
    co = (e * i - f * h, f * g - d * i, d * h - e * g)
    det = a * co[0] + b * co[1] + c * co[2]
    adjugate = jnp.stack(
        [
            jnp.stack([co[0], c * h - b * i, b * f - c * e], -1),
            jnp.stack([co[1], a * i - c * g, c * d - a * f], -1),
            jnp.stack([co[2], b * g - a * h, a * e - b * d], -1),
        ],
        -2,
    )
    return adjugate / det[..., None, None]


def solve3(A, b):
    """``A^-1 b`` for a 3 x 3 ``A`` and a 3-vector ``b``."""
    return inverse3(A) @ b


def solve_blocks(M_ss, M_sa: Coupling, M_aa, f_s, f_a):
    """``(x_s, x_a)`` of ``[[M_ss, M_sa], [M_sa^T, M_aa]] (x_s, x_a) = (f_s, f_a)`` (3 x 3 blocks,
    ``M_sa`` a :class:`Coupling`; module docstring)."""
    W = inverse3(M_aa)
    coupling = M_sa.times(W)
    x_s = solve3(M_ss - M_sa.after(coupling), f_s - coupling @ f_a)
    x_a = W @ (f_a - M_sa.transpose_times(x_s))
    return x_s, x_a
