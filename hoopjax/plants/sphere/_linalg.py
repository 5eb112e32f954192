r"""Small dense solves in closed form: what the sphere's equations and controller solve, 3 x 3 and
6 x 6 by its 3 x 3 blocks, as elementwise arithmetic that XLA fuses under ``vmap`` (a batched LAPACK
call per rollout step ran the sphere's loop at about a fifth of a hand-written kernel's speed;
docs/performance.md).

``inverse3`` is the adjugate over the determinant; :func:`solve_blocks` eliminates the second
block (the pendulum's) through its Schur complement,

.. math:: S = M_{ss} - M_{sa}M_{aa}^{-1}M_{as},\quad
          x_s = S^{-1}(f_s - M_{sa}M_{aa}^{-1}f_a),\quad x_a = M_{aa}^{-1}(f_a - M_{as}x_s),

exact for any invertible ``M`` whose block ``M_aa`` is invertible (the sphere's mass matrix is
symmetric positive definite, so both are). Both are differentiable.
"""

from __future__ import annotations

import jax.numpy as jnp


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


def solve_blocks(blocks, f_s, f_a):
    """``(x_s, x_a)`` of ``[[M_ss, M_sa], [M_as, M_aa]] (x_s, x_a) = (f_s, f_a)``, ``blocks =
    (M_ss, M_sa, M_as, M_aa)`` (3 x 3 each; module docstring)."""
    M_ss, M_sa, M_as, M_aa = blocks
    W = inverse3(M_aa)
    coupling = M_sa @ W
    x_s = solve3(M_ss - coupling @ M_as, f_s - coupling @ f_a)
    x_a = W @ (f_a - M_as @ x_s)
    return x_s, x_a
