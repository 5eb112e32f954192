r"""Vectorizable sine and cosine for float32 rollouts.

XLA's CPU backend lowers ``sin``/``cos`` to scalar library calls that do not
vectorize; in the closed-loop step they cost about 13x the rest of the
arithmetic together (measured: 182 vs 14 ns per rollout-step, docs/performance.md).
For float32 this module evaluates them with plain multiply-adds instead:
Cody-Waite reduction by pi/2 in three parts,

.. math:: x = n\,\tfrac{\pi}{2} + r,\quad |r| \le \tfrac{\pi}{4},

then the Cephes ``sinf``/``cosf`` minimax polynomials on ``[-pi/4, pi/4]`` and
the quadrant's sign/swap. The error is within 2 ulp of float32 for
``|x| <= 8192`` (tested); beyond, the reduction loses bits gradually, which a
rollout never reaches because states with ``|omega_a| > omega_a_limit`` are
frozen. Derivatives are exact (``custom_jvp``: d sin = cos, d cos = -sin).
float64 (and anything that is not float32) uses ``jnp.sin``/``jnp.cos``, so
accuracy tests run on the reference functions.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

_TWO_OVER_PI = 0.636619772367581343
# pi/2 = P1 + P2 + P3, P1 and P2 with few enough bits that n * P exact in float32.
_P1, _P2, _P3 = 1.5703125, 4.837512969970703125e-4, 7.54978995489188216e-8
_S1, _S2, _S3 = -1.6666654611e-1, 8.3321608736e-3, -1.9515295891e-4
_C1, _C2, _C3 = 4.166664568298827e-2, -1.388731625493765e-3, 2.443315711809948e-5


def _sincos_poly(x):
    n = jnp.round(x * _TWO_OVER_PI)
    r = ((x - n * _P1) - n * _P2) - n * _P3
    z = r * r
    s = r + r * z * (_S1 + z * (_S2 + z * _S3))
    c = 1.0 - 0.5 * z + z * z * (_C1 + z * (_C2 + z * _C3))
    quadrant = n.astype(jnp.int32) & 3
    swap = (quadrant & 1) == 1
    sin_x = jnp.where(swap, c, s)
    cos_x = jnp.where(swap, s, c)
    sin_x = jnp.where(quadrant >= 2, -sin_x, sin_x)
    cos_x = jnp.where((quadrant == 1) | (quadrant == 2), -cos_x, cos_x)
    return sin_x, cos_x


@jax.custom_jvp
def _sincos32(x):
    return _sincos_poly(x)


@_sincos32.defjvp
def _sincos32_jvp(primals, tangents):
    (x,), (dx,) = primals, tangents
    s, c = _sincos32(x)
    return (s, c), (c * dx, -s * dx)


#: Traced once per shape (jit caches its jaxpr), not at each of the hundreds of calls in a
#: rollout's trace: measured, this halves the time to trace a sweep's program.
_sincos32_traced = jax.jit(_sincos32)


def sincos(x):
    """(sin x, cos x); vectorizable polynomials for float32, ``jnp`` otherwise."""
    x = jnp.asarray(x)
    if x.dtype == jnp.float32:
        return _sincos32_traced(x)
    return jnp.sin(x), jnp.cos(x)


def sin(x):
    return sincos(x)[0]


def cos(x):
    return sincos(x)[1]
