"""References o_ref(t) of the tracked output (paper, Section IV: the hoop centre).

A :class:`Reference` pairs a pure function ``position(t, params)`` (static,
so it is part of the jit cache key) with its ``params`` pytree (data, so a
batch of amplitudes or set points vmaps). Velocity and acceleration come from
forward-mode autodiff, so any twice-differentiable o_ref(t) works.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp

from hoopjax._pytree import pytree_dataclass, static_field
from hoopjax.core import trig


@pytree_dataclass
class Reference:
    """o_ref(t) = position(t, params)."""

    params: Any = ()
    position: Callable = static_field(default=None)
    name: str = static_field(default="custom")

    def __call__(self, t):
        return self.position(t, self.params)

    def derivatives(self, t):
        """(o_ref, o_ref_dot, o_ref_ddot) at time ``t``."""

        def velocity(s):
            return jax.jvp(self, (s,), (jnp.ones_like(s),))

        (o_ref, o_dot), (_, o_ddot) = jax.jvp(velocity, (t,), (jnp.ones_like(t),))
        return o_ref, o_dot, o_ddot


def _constant(t, params):
    return params["position"] + 0.0 * t


def _ramp(t, params):
    return params["position"] + params["velocity"] * t


def _sine(t, params):
    return params["offset"] + params["amplitude"] * trig.sin(params["frequency"] * t)


def fixed_point(position=1.0) -> Reference:
    """Set-point stabilization, o_ref = position (paper scenario a: 1 m)."""
    return Reference(params={"position": position}, position=_constant, name="fixed_point")


def linear_velocity(velocity=0.1, position=0.0) -> Reference:
    """Constant-velocity tracking, o_ref = position + velocity t (scenario b: 0.1 t m)."""
    return Reference(
        params={"position": position, "velocity": velocity}, position=_ramp, name="linear_velocity"
    )


def sinusoidal(amplitude=1.0, frequency=0.2, offset=0.0) -> Reference:
    """Sinusoidal tracking, o_ref = offset + amplitude sin(frequency t) (scenario c: sin(0.2 t) m)."""
    return Reference(
        params={"amplitude": amplitude, "frequency": frequency, "offset": offset},
        position=_sine,
        name="sinusoidal",
    )


@dataclasses.dataclass(frozen=True)
class _UserFunction:
    """Hashable-by-identity wrapper so the same user function reuses compiled code."""

    fn: Callable

    def __call__(self, t, params):
        del params
        return self.fn(t)


def custom(o_ref: Callable[[jax.Array], jax.Array], name: str = "custom") -> Reference:
    """Any twice-differentiable, JAX-traceable o_ref(t) -> position (m)."""
    if not callable(o_ref):
        raise ValueError(f"a custom reference must be callable, got {type(o_ref).__name__}")
    return Reference(params=(), position=_UserFunction(o_ref), name=name)


SCENARIO_REFERENCES = {
    "fixed_point": fixed_point,
    "linear_velocity": linear_velocity,
    "sinusoidal": sinusoidal,
}
