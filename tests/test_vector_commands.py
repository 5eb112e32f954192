"""The generic core with a plant of two motors: a vector command through the torque limit, the
delay line and the monitors (the sphere's three torques go the same way)."""

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hoopjax._pytree import pytree_dataclass
from hoopjax.core import (
    AbstractController,
    AbstractPlant,
    ClosedLoop,
    Hardware,
    TorqueSource,
    custom,
    rollout,
    sampled,
)


class PointState(NamedTuple):
    p: jnp.ndarray  #: m, position in the plane (2,)
    v: jnp.ndarray  #: m/s (2,)


@pytree_dataclass
class PointMass(AbstractPlant):
    """A mass on a plane pushed by two perpendicular thrusters: two motors, ``tau`` in N."""

    mass: float = 2.0

    name = "point_mass"
    command_shape = (2,)
    reference_shape = (2,)

    def initial_state(self, x0):
        return PointState(jnp.asarray(x0[0]), jnp.asarray(x0[1]))

    def joint_speed(self, x):
        return x.v

    def field(self, x, tau, friction, reflected_inertia):
        return PointState(x.v, tau / self.mass)

    def output(self, x):
        return x.p

    def progress(self, x):  # a vector output names the scalar whose peak is reported
        return x.p[0]

    def actuator_speed(self, x):
        return jnp.sqrt(jnp.sum(x.v**2))


class NoState(NamedTuple):
    pass


@pytree_dataclass
class PD(AbstractController):
    kp: float = 4.0
    kd: float = 3.0
    mass: float = 2.0  #: the nominal mass, for the reference's acceleration

    def init(self, x0):
        return NoState()

    def evaluate(self, state, y, ref):
        return self.mass * ref[2] - self.kp * (y.p - ref[0]) - self.kd * (y.v - ref[1]), NoState()


def circle(t):
    return jnp.stack([jnp.cos(0.5 * t), jnp.sin(0.5 * t)])


def test_a_two_motor_plant_runs_through_limit_delay_and_monitors():
    dt, n = 0.01, 600
    system = ClosedLoop(plant=PointMass(), controller=PD(), reference=custom(circle)).with_hardware(
        Hardware(actuator=TorqueSource(tau_max=1.5), timing=sampled(50.0, dt, delay=1))
    )
    x0 = (jnp.array([-1.0, 1.0]), jnp.zeros(2))
    run = jax.jit(rollout, static_argnames=("n_steps", "record"))
    trajectory, metrics = run(system, x0, dt, n_steps=n, record=True)
    tau = np.asarray(trajectory.tau)
    assert tau.shape == (n + 1, 2) and int(metrics.status) == 0
    assert np.all(tau[:2] == 0.0)  # one period (2 steps) of delay: the line holds both motors' zeros
    assert np.max(np.abs(tau)) == pytest.approx(1.5)  # each motor clipped at the limit
    # The monitors reduce over the motors: the largest |tau_i|, the sum of tau_i^2.
    assert float(metrics.max_abs_tau) == pytest.approx(np.max(np.abs(tau)))
    assert float(metrics.effort) == pytest.approx(dt * np.sum(tau[:-1] ** 2), rel=1e-5)
    error = np.linalg.norm(np.asarray(trajectory.states.p)[-1] - np.asarray(circle(n * dt)))
    assert error < 0.1  # from 2.24 m: tracks the circle, a period of delay behind
    # A batch of plants vmaps like the hoop's.
    masses = jnp.array([1.0, 4.0])
    batched = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (2, *jnp.shape(x))), system)
    batched = batched.__class__(**{**batched.__dict__, "plant": PointMass(mass=masses)})
    _, many = jax.vmap(lambda s: run(s, x0, dt, n_steps=n, record=False))(batched)
    assert many.effort.shape == (2,) and float(many.effort[1]) != float(many.effort[0])
