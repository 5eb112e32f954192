"""The closed-loop state and the closed-loop system pytree."""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from hoopjax._pytree import pytree_dataclass
from hoopjax.control.pid import Controller
from hoopjax.control.references import Reference
from hoopjax.model.params import PlantParams


class State(NamedTuple):
    """(o, omega, theta_a, omega_a, o_int); o_dot = -r omega, theta_a_dot = omega_a.

    o: hoop-centre position along the incline (m); omega: hoop angular
    velocity (rad/s); theta_a: actuator angle (0 = centre of mass straight
    below the hoop centre); omega_a: actuator angular velocity; o_int: the
    PID integral state of eq. (IntegratorError).
    """

    o: jnp.ndarray
    omega: jnp.ndarray
    theta_a: jnp.ndarray
    omega_a: jnp.ndarray
    o_int: jnp.ndarray


#: The paper's initial state: o(0) = -2 m, omega(0) = -0.1, theta_a(0) = 0, omega_a(0) = 0.1.
PAPER_INITIAL_STATE = State(o=-2.0, omega=-0.1, theta_a=0.0, omega_a=0.1, o_int=0.0)


def as_state(x, dtype) -> State:
    """A :class:`State` (or a length-5 sequence) as a State of ``dtype`` arrays."""
    if not isinstance(x, State):
        values = tuple(x)
        if len(values) != 5:
            raise ValueError(
                f"an initial state has 5 components (o, omega, theta_a, omega_a, o_int), got {len(values)}"
            )
        x = State(*values)
    return State(*(jnp.asarray(v, dtype=dtype) for v in x))


@pytree_dataclass
class ClosedLoop:
    """Everything that defines one closed-loop rollout except its initial state.

    A pytree: batch any leaf (a plant parameter, a gain, the incline ``beta``
    in rad, a reference parameter) and vmap over it, brax-style.
    """

    plant: PlantParams
    controller: Controller
    reference: Reference
    beta: float = 0.0
