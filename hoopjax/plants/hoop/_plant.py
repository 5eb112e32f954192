r"""The hoop robot as a plant of the core: its states and :class:`Hoop`, the true robot on its incline.

The state the loop integrates is :class:`PlantState` ``(o, omega, theta_a, omega_a)``
with ``o_dot = -r omega`` and ``theta_a_dot = omega_a`` (paper, Section III); the
accelerations are :func:`hoopjax.plants.hoop.dynamics.loaded_accelerations`. The
user's initial state and a trajectory's ``states`` are :class:`State`, which adds the
controller's integral ``o_int``.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from hoopjax._pytree import pytree_dataclass, resolve_dtype
from hoopjax._validate import describe, require_finite
from hoopjax.core import AbstractPlant
from hoopjax.plants.hoop import defaults, dynamics
from hoopjax.plants.hoop._friction import joint_friction_torque, joint_speed, rolling_resistance_torque
from hoopjax.plants.hoop._params import PlantParams, validate_plant, warn_if_no_equilibrium
from hoopjax.plants.hoop.defaults import NAME


class State(NamedTuple):
    """(o, omega, theta_a, omega_a, o_int); o_dot = -r omega, theta_a_dot = omega_a.

    o: hoop-centre position along the incline (m); omega: hoop angular
    velocity (rad/s); theta_a: actuator angle (0 = centre of mass straight
    below the hoop centre); omega_a: actuator angular velocity; o_int: the
    PID integral state of eq. (IntegratorError) (for another controller, the
    initial value of its integral state, if it has one).
    """

    o: jnp.ndarray
    omega: jnp.ndarray
    theta_a: jnp.ndarray
    omega_a: jnp.ndarray
    o_int: jnp.ndarray


class PlantState(NamedTuple):
    """The plant's own state: (o, omega, theta_a, omega_a), as in :class:`State`."""

    o: jnp.ndarray
    omega: jnp.ndarray
    theta_a: jnp.ndarray
    omega_a: jnp.ndarray


class Noise(NamedTuple):
    """The hoop's sensor noise: standard deviations of the additive Gaussian noise per measured
    channel (SI units; a robot file's [noise], ``defaults.NOISE_CHANNELS``)."""

    o: float = 0.0  #: m (the hoop encoder's, as a position: its angle noise times r)
    omega: float = 0.0  #: rad/s
    theta_a: float = 0.0  #: rad
    omega_a: float = 0.0  #: rad/s


#: The paper's initial state: o(0) = -2 m, omega(0) = -0.1, theta_a(0) = 0, omega_a(0) = 0.1.
PAPER_INITIAL_STATE = State(*defaults.PAPER_INITIAL_STATE)


def as_state(x, dtype=None) -> State:
    """A :class:`State` (or a length-5 sequence) as a State of ``dtype`` arrays (default float32)."""
    dtype = resolve_dtype(dtype)
    if isinstance(x, (dict, str, bytes)) or (not isinstance(x, State) and np.ndim(x) == 0):
        raise ValueError(
            "an initial state is a State or 5 numbers (o, omega, theta_a, omega_a, o_int), "
            f"got {type(x).__name__} {x!r}"
        )
    if not isinstance(x, State):
        values = tuple(x)
        if len(values) != 5:
            raise ValueError(
                f"an initial state has 5 components (o, omega, theta_a, omega_a, o_int), got {len(values)}"
            )
        x = State(*values)
    for name, value in zip(State._fields, x, strict=True):
        if isinstance(value, (str, bytes, list, tuple, dict)):
            raise ValueError(f"x0.{name} must be a number or an array, got {value!r}")
    return State(*(jnp.asarray(v, dtype=dtype) for v in x))


@pytree_dataclass
class Hoop(AbstractPlant):
    """The true hoop robot: its parameters and the incline ``beta`` (rad), unknown to the controller.

    Joint friction and rolling resistance come as the loop's ``friction``
    (:class:`~hoopjax.plants.hoop.Friction`). Paths for ``hoopjax.utils.batch``:
    ``plant.params.m_h``, ``plant.beta``, ...
    """

    params: PlantParams = PlantParams()
    beta: float = 0.0

    name = NAME
    has_sensor_channels = True

    def initial_state(self, x0) -> PlantState:
        return PlantState(x0.o, x0.omega, x0.theta_a, x0.omega_a)

    def report_state(self, x: PlantState, integral) -> State:
        return State(*x, jnp.broadcast_to(integral, jnp.shape(x.o)))

    def joint_speed(self, x: PlantState):
        return joint_speed(x.omega, x.omega_a)

    def field(self, x: PlantState, tau, friction, reflected_inertia) -> PlantState:
        hoop_torque = None
        if friction is not None:
            tau = tau + joint_friction_torque(friction, joint_speed(x.omega, x.omega_a))
            hoop_torque = rolling_resistance_torque(friction, self.params, self.beta, x.omega)
        omega_dot, omega_a_dot = dynamics.loaded_accelerations(
            self.params, self.beta, x.theta_a, x.omega_a, tau, hoop_torque, reflected_inertia
        )
        return PlantState(o=-self.params.r * x.omega, omega=omega_dot, theta_a=x.omega_a, omega_a=omega_a_dot)

    def equation_input(self, x: PlantState, tau):
        """tau_u = input_map(plant, theta_a) tau: the input of the hoop equation."""
        return dynamics.input_map(self.params, x.theta_a) * tau

    def output(self, x: PlantState):
        return x.o

    def actuator_speed(self, x: PlantState):
        return jnp.abs(x.omega_a)

    def excursion(self, x: PlantState):
        """The actuator's height above its lowest point as a fraction of its highest,
        ``(1 - cos(theta_a + beta)) / 2 = sin^2((theta_a + beta) / 2)`` (its potential energy is
        ``-m_a g l cos(theta_a + beta)``): 1 at the top, past which it goes around and runs away
        (docs/model.md). Written as the square of a sine, which keeps its precision near 0 and 1."""
        return jnp.sin(0.5 * (x.theta_a + self.beta)) ** 2

    def sensor_channels(self, x: PlantState):
        """Encoders read the hoop angle theta = -o/r and theta_a; rate sensors omega and omega_a."""
        return (-x.o / self.params.r, x.theta_a), (x.omega, x.omega_a)

    def from_channels(self, angles, rates, like):
        (theta, theta_a), (omega, omega_a) = angles, rates
        return type(like)(-self.params.r * theta, omega, theta_a, omega_a)

    def channel_noise(self, noise):
        """The position noise (m) is the hoop angle's noise times r."""
        return (noise.o / self.params.r, noise.theta_a), (noise.omega, noise.omega_a)

    def validate(self, name: str = "plant") -> None:
        validate_plant(self.params, name=name)
        beta = require_finite("beta", self.beta)
        if beta is not None:
            if np.any(np.abs(beta) >= np.pi / 2):
                raise ValueError(f"|beta| must be below 90 degrees, got {describe(np.degrees(beta))} degrees")
            warn_if_no_equilibrium(self.params, beta)
