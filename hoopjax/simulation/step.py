"""The closed-loop vector field and the pure, jittable step function."""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from hoopjax._validate import describe, require_finite, require_positive
from hoopjax.control.pid import Controller, control, validate_gains
from hoopjax.control.references import Reference
from hoopjax.model import dynamics
from hoopjax.model.params import PlantParams, validate_plant, warn_if_no_equilibrium
from hoopjax.simulation.integrators import rk4_step
from hoopjax.simulation.state import ClosedLoop, State


class StepInfo(NamedTuple):
    """Signals at the start of a step: reference position and the two torques."""

    o_ref: jnp.ndarray
    tau: jnp.ndarray
    tau_u: jnp.ndarray


def vector_field(system: ClosedLoop, state: State, t):
    """Closed-loop time derivative of ``state`` at time ``t``, plus the signals there.

    The plant (true parameters, true incline) is driven by the motor torque that
    the controller computes from its nominal model (paper, Sections III-IV).
    """
    o_ref, o_ref_dot, _ = system.reference.derivatives(t)
    u = control(system.controller, *state, o_ref, o_ref_dot)
    omega_dot, omega_a_dot = dynamics.accelerations(
        system.plant, system.beta, state.theta_a, state.omega_a, u.tau
    )
    derivative = State(
        o=-system.plant.r * state.omega,
        omega=omega_dot,
        theta_a=state.omega_a,
        omega_a=omega_a_dot,
        o_int=u.o_int_dot,
    )
    return derivative, StepInfo(o_ref=o_ref, tau=u.tau, tau_u=u.tau_u)


def step(system: ClosedLoop, state: State, t, dt) -> State:
    """Advance ``state`` from ``t`` to ``t + dt`` with one RK4 step (pure; jit/vmap/grad-safe)."""
    return rk4_step(lambda y, s: vector_field(system, y, s), state, t, dt)[0]


def validate_system(system: ClosedLoop) -> None:
    """Boundary checks on concrete inputs: ValueError for impossible ones, warnings otherwise."""
    validate_plant(system.plant, name="plant")
    validate_plant(system.controller.nominal, name="controller nominal plant", warn=False)
    validate_gains(system.controller.gains)
    beta = require_finite("beta", system.beta)
    if beta is not None:
        if np.any(np.abs(beta) >= np.pi / 2):
            raise ValueError(f"|beta| must be below 90 degrees, got {describe(np.degrees(beta))} degrees")
        warn_if_no_equilibrium(system.plant, beta)


def make_step(plant: PlantParams, controller: Controller, reference: Reference, beta, dt):
    """A pure ``step(state, t) -> state`` for the given closed loop (fixed-step RK4).

    Jit it, vmap it over states, or call ``make_step`` inside a function that
    is vmapped or differentiated with respect to gains and parameters (it
    accepts traced leaves; validation then happens where they were concrete).
    """
    system = ClosedLoop(plant=plant, controller=controller, reference=reference, beta=beta)
    validate_system(system)
    require_positive("dt", dt)

    def closed_loop_step(state: State, t) -> State:
        return step(system, state, t, dt)

    return closed_loop_step
