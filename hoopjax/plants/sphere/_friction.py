r"""The sphere's dissipative loads: friction at the pendulum's joint and rolling resistance.

Off unless a :class:`hoopjax.core.Friction` is given. With the joint's relative speed
``w = omega_a - omega_s`` (the motor does work ``tau . w``) and the smoothed direction
:math:`\mathrm{sgn}_\epsilon(v) = \tanh(|v|/\epsilon)\,v/|v|` (0 at rest; in one dimension the
hoop's ``tanh(v / e)``):

.. math::

    \tau_f = -b\,w - \tau_C\,\mathrm{sgn}_\epsilon(w)
    \qquad \text{(on the pendulum, } -\tau_f \text{ on the shell, as the motor's)}

    \tau_{rr} = -C_{rr}\,(m_s + m_a)\,g\cos\beta\; r\;\mathrm{sgn}_\epsilon(\omega_{s,1}, \omega_{s,2}, 0)
    \qquad \text{(rolling resistance, a torque on the shell)}

The coefficients are scalars (an array of them is a batch of robots, not one per axis). The rolling
resistance opposes the rolling components of the shell's spin, with the static normal
load, as the hoop's does; spinning about the normal is free. Confined to the e1-e3 plane both are
the hoop's (tested). Both only remove energy.
"""

from __future__ import annotations

import jax.numpy as jnp

from hoopjax._small_arrays import dot
from hoopjax.core import Friction
from hoopjax.plants.sphere._params import SphereParams


def smooth_direction(v, e):
    """``tanh(|v| / e) v / |v|``: 0 at ``v = 0``, where its Jacobian is ``1 / e`` (no NaN)."""
    speed_squared = dot(v, v)[..., None]
    moving = speed_squared > 0
    speed = jnp.sqrt(jnp.where(moving, speed_squared, 1.0))
    return jnp.where(moving, jnp.tanh(speed / e) / speed, 1.0 / e) * v


def joint_friction_torque(f: Friction, w):
    """tau_f = -b w - tau_C sgn_e(w): added to the motor torque (N m, plane frame)."""
    return -f.viscous * w - f.coulomb * smooth_direction(w, f.smoothing_speed)


def rolling_resistance_torque(f: Friction, p: SphereParams, beta, omega_s):
    """tau_rr = -C_rr (m_s + m_a) g cos(beta) r sgn_e(omega_s1, omega_s2, 0): a torque on the shell."""
    rolling = omega_s * jnp.asarray([1.0, 1.0, 0.0], omega_s.dtype)
    normal_load = (p.m_s + p.m_a) * p.g * jnp.cos(beta)
    return -f.rolling * normal_load * p.r * smooth_direction(rolling, f.smoothing_speed)
