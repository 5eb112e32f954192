r"""What the closed loop asks of a plant: the interface every robot implements.

A plant is a frozen pytree of the true robot's parameters and its environment
(for the hoop: its masses, inertias and radius, and the incline). The loop
(:mod:`hoopjax.core._loop`), the rollout and its monitors call only the
methods below and import nothing of any robot; each robot's folder under
``hoopjax/plants/`` implements them and imports the core.

Its state ``x`` is a pytree of the plant's own continuous state; the loop
integrates ``dx/dt = field(x, tau, friction, reflected_inertia)`` by RK4. The
command ``tau`` and the joint speeds have the shape :attr:`AbstractPlant.command_shape`
(``()`` for one motor); actuators act elementwise on it, and the delay line holds its shape.
The effort monitor and the supply energy sum over the motors (tested with a two-motor plant).

Methods with a body are optional capabilities: a plant overrides them when its
robot has them.
"""

from __future__ import annotations

import abc
from typing import Any, ClassVar

import jax.numpy as jnp

from hoopjax._small_arrays import dot


class PlantWarning(UserWarning):
    """A plant that is physically valid but outside the paper's assumptions."""


class AbstractPlant(abc.ABC):
    """The true robot and its environment, and its equations of motion.

    Subclasses are frozen dataclasses registered as pytrees
    (:func:`hoopjax._pytree.pytree_dataclass`); every numeric parameter is a leaf,
    so a batch of plants vmaps like any other pytree.
    """

    #: The name the plant registry (:mod:`hoopjax.plants`) knows it by.
    name: ClassVar[str] = ""
    #: The shape of the command and of the joint speeds (one motor: ``()``).
    command_shape: ClassVar[tuple] = ()
    #: The shape of the reference the output follows (a position on a line: ``()``).
    reference_shape: ClassVar[tuple] = ()
    #: Whether sensors can read it (it implements :meth:`sensor_channels` and the two after it).
    has_sensor_channels: ClassVar[bool] = False
    #: Whether each rate channel is the derivative of the angle channel of its index, so that a
    #: velocity estimator may difference the angles (the hoop's; not the sphere's attitude).
    velocities_from_angles: ClassVar[bool] = True
    #: Whether its joint takes an actuator's reflected inertia (a geared DC motor's rotor).
    takes_reflected_inertia: ClassVar[bool] = True
    #: Whether the loop integrates it with RK4's four stages as one loop, compiling its field
    #: (and a continuous controller) once instead of four times (:func:`~hoopjax.core.rk4_step`):
    #: for a field of hundreds of operations (the sphere's), not a cheap one (the hoop's).
    rolled_rk4: ClassVar[bool] = False

    # The state --------------------------------------------------------------------------

    @abc.abstractmethod
    def initial_state(self, x0) -> Any:
        """The plant's own state at t = 0 from the user's initial state ``x0``."""

    def report_state(self, x, integral) -> Any:
        """The user's view of a state: the plant state with the controller's integral state
        (what a :class:`~hoopjax.core.Trajectory` records as ``states``). Default: ``x``."""
        del integral
        return x

    # Dynamics ---------------------------------------------------------------------------

    @abc.abstractmethod
    def joint_speed(self, x):
        """The speed at which the actuator's torque does work (rad/s, ``command_shape``)."""

    @abc.abstractmethod
    def field(self, x, tau, friction, reflected_inertia) -> Any:
        """dx/dt under the actuator torque ``tau`` (N m), with the plant's dissipative loads
        ``friction`` (its own type, or None) and the inertia the actuator reflects onto the
        joint (kg m^2, or None)."""

    def retract(self, x):
        """The state after an integration step, put back on the plant's configuration manifold
        (a sphere's attitude quaternions renormalized to unit length). RK4 integrates ``field``
        in the state's coordinates and the loop applies this after every step. Default: ``x``."""
        return x

    def equation_input(self, x, tau):
        """The input ``tau`` makes in the plant's equations of motion (recorded as ``tau_u``).
        Default: ``tau`` itself."""
        del x
        return tau

    # Tracking and health ----------------------------------------------------------------

    @abc.abstractmethod
    def output(self, x):
        """The tracked output (m): what the reference prescribes."""

    def tracking_error(self, x, reference):
        """|output - reference| (m): the magnitude the monitors integrate and bound."""
        error = self.output(x) - reference
        if jnp.ndim(error) == 0:
            return jnp.abs(error)
        return jnp.sqrt(dot(error, error))

    def progress(self, x):
        """A scalar coordinate of the output whose peak the metrics report (default: the
        output itself, for a scalar output)."""
        return self.output(x)

    @abc.abstractmethod
    def actuator_speed(self, x):
        """The actuator's speed magnitude (rad/s), bounded by a rollout's ``omega_a_limit``."""

    def excursion(self, x):
        """How far the state has gone toward the robot's way of failing, in [0, 1] (1: there);
        its peak over a rollout enters the failure margin (:func:`hoopjax.sweeps.failure_margin`)
        and guides the searches for rare failures to them. Default 0 (no such mode known)."""
        return jnp.zeros_like(self.actuator_speed(x))

    # Sensors ----------------------------------------------------------------------------

    def sensor_channels(self, x) -> tuple[tuple, tuple]:
        """``(angles, rates)``: what encoders and rate sensors read (rad, rad/s), each a tuple
        of scalars (there may be more rates than angles). Sensors need it; a plant without it
        cannot be given sensors."""
        raise NotImplementedError(f"plant {self.name or type(self).__name__} has no sensor channels")

    def from_channels(self, angles, rates, like) -> Any:
        """The measured plant state from measured ``(angles, rates)`` (``like``: the true
        state, for its structure)."""
        raise NotImplementedError(f"plant {self.name or type(self).__name__} has no sensor channels")

    def channel_noise(self, noise) -> tuple[tuple, tuple]:
        """The noise standard deviations ``(of angles, of rates)`` from a noise description."""
        raise NotImplementedError(f"plant {self.name or type(self).__name__} has no sensor channels")

    # Boundary checks --------------------------------------------------------------------

    def validate(self, name: str = "plant") -> None:
        """ValueError for impossible concrete values; warnings outside the model's assumptions."""
        del name
