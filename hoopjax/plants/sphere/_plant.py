"""The spherical robot as the core simulates it: :class:`Sphere`, an :class:`~hoopjax.core.AbstractPlant`."""

from __future__ import annotations

import warnings
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from hoopjax._pytree import pytree_dataclass
from hoopjax._small_arrays import dot
from hoopjax._validate import describe, require_finite, require_positive
from hoopjax.core import AbstractPlant, PlantWarning
from hoopjax.plants.sphere import dynamics
from hoopjax.plants.sphere._friction import joint_friction_torque, rolling_resistance_torque
from hoopjax.plants.sphere._params import PARAM_FIELDS, SphereParams
from hoopjax.plants.sphere.defaults import NAME
from hoopjax.plants.sphere.dynamics import SphereState


class Noise(NamedTuple):
    """The sphere's sensor noise: standard deviations of the additive Gaussian noise per measured
    channel (SI units; a robot file's [noise], ``defaults.NOISE_CHANNELS``)."""

    p: float = 0.0  #: m, on each coordinate of the centre (odometry: the rolled angle's noise times r)
    attitude: float = 0.0  #: rad, on each component of the pendulum's attitude (its rotation vector)
    omega_s: float = 0.0  #: rad/s, on each component of the shell's rate (a gyro)
    omega_a: float = 0.0  #: rad/s, on each component of the pendulum's rate (a gyro)


def rotation_vector(q):
    """The rotation vector ``angle * axis`` of the unit quaternion ``q`` (its angle in [0, pi]: ``q``
    and ``-q`` give the same); differentiable at the identity, where it is ``2 v / w``."""
    q = q * jnp.where(q[..., :1] < 0, -1.0, 1.0)
    w, v = q[..., 0], q[..., 1:]
    s2 = dot(v, v)
    small = s2 < 1e-12
    s = jnp.sqrt(jnp.where(small, 1.0, s2))
    factor = jnp.where(small, 2.0 / w, 2.0 * jnp.arctan2(s, w) / s)
    return factor[..., None] * v


def from_rotation_vector(phi):
    """The unit quaternion (scalar first) of the rotation vector ``phi``."""
    t2 = dot(phi, phi)
    small = t2 < 1e-12
    t = jnp.sqrt(jnp.where(small, 1.0, t2))
    half = jnp.where(small, 0.5 - t2 / 48.0, jnp.sin(0.5 * t) / t)
    return jnp.concatenate(
        [jnp.where(small, 1.0 - t2 / 8.0, jnp.cos(0.5 * t))[..., None], half[..., None] * phi], -1
    )


#: How far from 1 an initial quaternion's norm may be (a unit quaternion written to 9 digits).
UNIT_TOLERANCE = 1e-6


def _as_vector(name: str, value, size: int):
    array = require_finite(name, value)
    if array is not None and array.shape != (size,):
        raise ValueError(f"{name} must have {size} components, got shape {array.shape}")
    return jnp.asarray(value)


@pytree_dataclass
class Sphere(AbstractPlant):
    """The true spherical robot and its incline: its parameters, the slope ``beta`` (rad) and the
    direction ``psi`` (rad) in the plane along which the plane rises (docs/sphere.md).

    Its state is a :class:`~hoopjax.plants.sphere.SphereState`; its command ``tau`` the motor torque
    on the pendulum (N m, plane frame, ``-tau`` on the shell); its output the shell centre's position
    ``(x, y)`` (m). Its dissipative loads take a :class:`hoopjax.core.Friction`
    (:mod:`hoopjax.plants.sphere._friction`). Its motors may be geared DC motors, one per axis of
    an orthonormal triad, each seeing its component of ``omega_a - omega_s``; their rotors'
    ``reflected_inertia`` enters its equations (:func:`~hoopjax.plants.sphere.dynamics.blocks`).
    """

    params: SphereParams = SphereParams()
    beta: float = 0.0
    psi: float = 0.0

    name = NAME
    command_shape = (3,)
    reference_shape = (2,)
    has_sensor_channels = True
    velocities_from_angles = False
    # Its field and controller are ~700 operations a stage: compiled once, the closed loop
    # compiles 1.3-2.5x as fast and runs up to 1.5x faster (about as fast at 64 rollouts;
    # docs/performance.md).
    rolled_rk4 = True

    def initial_state(self, x0) -> SphereState:
        if not isinstance(x0, SphereState):
            raise ValueError(f"the sphere's initial state is a SphereState, got {type(x0).__name__}")
        x = SphereState(
            p=_as_vector("x0.p", x0.p, 2),
            q_s=_as_vector("x0.q_s", x0.q_s, 4),
            q_a=_as_vector("x0.q_a", x0.q_a, 4),
            omega_s=_as_vector("x0.omega_s", x0.omega_s, 3),
            omega_a=_as_vector("x0.omega_a", x0.omega_a, 3),
        )
        for name in ("q_s", "q_a"):
            q = require_finite(f"x0.{name}", getattr(x, name))
            if q is not None and abs(float(np.linalg.norm(q)) - 1.0) > UNIT_TOLERANCE:
                raise ValueError(f"x0.{name} must be a unit quaternion, got norm {np.linalg.norm(q):.9g}")
        return x

    def joint_speed(self, x):
        """The pendulum's speed relative to the shell (rad/s, 3 motors): the motor's power is
        ``tau . (omega_a - omega_s)``."""
        return x.omega_a - x.omega_s

    def field(self, x, tau, friction, reflected_inertia):
        shell_torque = None
        if friction is not None:  # docs/sphere.md: joint friction adds to the motor's torque
            tau = tau + joint_friction_torque(friction, self.joint_speed(x))
            shell_torque = rolling_resistance_torque(friction, self.params, self.beta, x.omega_s)
        p, beta, psi = self.params, self.beta, self.psi
        return dynamics.vector_field(p, x, tau, beta, psi, shell_torque, reflected_inertia)

    def retract(self, x):
        """Both attitude quaternions renormalized to unit length (RK4 does not keep it; docs/sphere.md)."""
        return x._replace(
            q_s=x.q_s / jnp.sqrt(dot(x.q_s, x.q_s))[..., None],
            q_a=x.q_a / jnp.sqrt(dot(x.q_a, x.q_a))[..., None],
        )

    def output(self, x):
        return x.p

    def progress(self, x):
        """The e1 coordinate of the shell's centre (m)."""
        return x.p[..., 0]

    def actuator_speed(self, x):
        """|omega_a| (rad/s), the pendulum's angular speed."""
        return jnp.sqrt(dot(x.omega_a, x.omega_a))

    def excursion(self, x):
        """The pendulum's height toward the top, ``(1 + b3 . g_hat) / 2``: 0 hanging, 1 inverted."""
        b3 = dynamics.rotation(x.q_a)[..., :, 2]
        down = dynamics.gravity(self.params, self.beta, self.psi) / self.params.g
        return 0.5 * (1.0 + dot(b3, down))

    def sensor_channels(self, x):
        """Angles: the rolled angles ``x / r`` and ``-y / r`` (odometry; their rates are ``omega_s2``
        and ``omega_s1``) and the pendulum's attitude as its rotation vector (an IMU's estimate);
        rates: ``omega_s`` and ``omega_a`` (gyros, plane frame). The shell's attitude is not
        measured (no controller uses it)."""
        phi = rotation_vector(x.q_a)
        r = self.params.r
        angles = (x.p[..., 0] / r, -x.p[..., 1] / r, phi[..., 0], phi[..., 1], phi[..., 2])
        rates = tuple(x.omega_s[..., i] for i in range(3)) + tuple(x.omega_a[..., i] for i in range(3))
        return angles, rates

    def from_channels(self, angles, rates, like):
        r = self.params.r
        return like._replace(
            p=jnp.stack([r * angles[0], -r * angles[1]], -1),
            q_a=from_rotation_vector(jnp.stack(angles[2:], -1)),
            omega_s=jnp.stack(rates[:3], -1),
            omega_a=jnp.stack(rates[3:], -1),
        )

    def channel_noise(self, noise):
        """The position noise (m) is the rolled angles' noise times r."""
        p = noise.p / self.params.r
        return (p, p, noise.attitude, noise.attitude, noise.attitude), (noise.omega_s,) * 3 + (
            noise.omega_a,
        ) * 3

    def validate(self, name: str = "plant") -> None:
        p = self.params
        values = {field: require_positive(f"{name}: {field}", getattr(p, field)) for field in PARAM_FIELDS}
        J = [values[k] for k in ("J_1", "J_2", "J_3")]
        if all(j is not None for j in J):
            for i in range(3):
                if np.any(J[i] > J[(i + 1) % 3] + J[(i + 2) % 3]):
                    raise ValueError(
                        f"{name}: the pendulum's inertias violate the triangle inequality: "
                        f"J_{i + 1} = {describe(J[i])} exceeds the sum of the other two"
                    )
        if all(values[k] is not None for k in ("J_1", "J_2", "m_a", "l", "r")):
            joint = np.minimum(values["J_1"], values["J_2"]) + values["m_a"] * values["l"] ** 2
            if np.any(joint <= values["m_a"] * values["r"] * values["l"]):
                warnings.warn(
                    f"{name}: min(J_1, J_2) + m_a l^2 <= m_a r l, so the motor torque's effect on the "
                    "shell's rolling (B of its equation, the hoop's input map) passes through zero at "
                    "some pendulum tilt",
                    PlantWarning,
                    stacklevel=2,
                )
        beta = require_finite(f"{name}: beta", self.beta)
        if beta is not None and np.any(np.abs(beta) >= np.pi / 2):
            raise ValueError(
                f"{name}: |beta| must be below 90 degrees, got {describe(np.degrees(beta))} degrees"
            )
        require_finite(f"{name}: psi", self.psi)
