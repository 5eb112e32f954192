r"""A sampled controller as a program: what runs at one control instant, traced once.

At each control instant the sampled loop (:func:`hoopjax.core.controller_step`) computes

.. math:: u_k = \mathrm{limit}(\kappa(c_k, y_k, r_k)), \qquad c_{k+1} = c_k + T_c\,\dot c(c_k, y_k, r_k)

(forward Euler, or the controller's own discrete law), from the measured plant state
``y_k`` and the reference ``r_k = (position, velocity, acceleration)``. A
:class:`ControllerProgram` holds that law with its parameters made concrete (the
controller's pytree, the actuator's command limit, the period ``T_c``), and traces it,
and the controller's ``init``, to jaxprs of flat inputs for :mod:`._c` to translate.
It is generic: the plant tells it the measured state's structure and names
(:class:`~hoopjax.core.ControllerInterface`).
"""

from __future__ import annotations

import contextlib
import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hoopjax._pytree import cast_floats
from hoopjax.core import (
    AbstractActuator,
    AbstractController,
    AbstractPlant,
    ControllerInterface,
    controller_step,
)

PRECISIONS = ("float64", "float32")


#: The parameters every program has beside the controller's own.
COMMON_PARAMETERS = {
    "period": ("s", "control period"),
    "actuator.tau_max": ("N m", "limit of the torque command, |u| <= limit"),
}


def path_name(path) -> str:
    """``gains.kp`` for the key path of a leaf."""
    parts = []
    for key in path:
        if isinstance(key, jax.tree_util.GetAttrKey):
            parts.append(key.name)
        elif isinstance(key, jax.tree_util.DictKey):
            parts.append(str(key.key))
        elif isinstance(key, jax.tree_util.SequenceKey):
            parts.append(str(key.idx))
        else:
            parts.append(str(key))
    return ".".join(parts)


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One element of a parameter leaf: its path (``K[3]`` for an array element), value, unit."""

    path: str
    value: float
    unit: str
    meaning: str


@dataclasses.dataclass(frozen=True)
class ControllerProgram:
    """The controller of a sampled loop at one control instant, with concrete parameters.

    ``controller`` and ``actuator``: the loop's (only the actuator's command limit is part
    of the program); ``plant``: for the measured state's structure (``like``, a plant
    state) and the user's initial state; ``period_steps`` and ``dt``: the control period in
    plant steps of ``dt`` seconds; ``precision``: ``"float64"`` or ``"float32"``, the arithmetic
    of the program and of its C.

    The period is computed as the loop computes it, ``period_steps * dt`` in the precision
    (float32: 5 * 0.001f = 0.0050000004 s, not 0.005f).
    """

    controller: AbstractController
    actuator: AbstractActuator
    plant: AbstractPlant
    like: Any
    period_steps: int
    dt: float
    interface: ControllerInterface
    precision: str = "float64"

    def __post_init__(self):
        if self.precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {', '.join(PRECISIONS)}, got {self.precision!r}")
        if (
            isinstance(self.period_steps, bool)
            or not isinstance(self.period_steps, int)
            or self.period_steps < 1
        ):
            raise ValueError(f"period_steps must be a positive whole number, got {self.period_steps!r}")
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"dt must be positive and finite, got {self.dt!r}")
        n = len(jax.tree_util.tree_leaves(self.like))
        if n != len(self.interface.measurement):
            raise ValueError(
                f"the interface names {len(self.interface.measurement)} measured values, the plant has {n}"
            )

    @property
    def dtype(self):
        return jnp.dtype(self.precision)

    @property
    def period(self) -> float:
        """The control period (s), as the loop computes it in the program's precision."""
        real = np.dtype(self.precision).type
        return float(real(self.period_steps) * real(self.dt))

    # Flat views ---------------------------------------------------------------------------------

    def _tree(self):
        return cast_floats(
            {"controller": self.controller, "actuator": self.actuator, "period": self.period}, self.dtype
        )

    def parameters(self) -> list[Parameter]:
        """Every element of every parameter leaf, in the order the traced programs take them."""
        out = []
        with _precision(self.precision):
            flat, _ = jax.tree_util.tree_flatten_with_path(self._tree())
        for path, leaf in flat:
            name = path_name(path)
            short = name.removeprefix("controller.")
            known = {**COMMON_PARAMETERS, **self.interface.parameters}
            array = np.asarray(leaf)
            for index in np.ndindex(array.shape):
                element = short + "".join(f"[{i}]" for i in index)
                unit, meaning = known.get(element) or known.get(short) or ("", "")
                out.append(Parameter(element, float(array[index]), unit, meaning))
        return out

    def state_length(self) -> int:
        """The number of scalars of the controller's state."""
        with _precision(self.precision):
            state = self.init(self._zeros(len(self.interface.measurement)))
        return int(sum(np.size(leaf) for leaf in jax.tree_util.tree_leaves(state)))

    def command_shape(self) -> tuple:
        return tuple(type(self.plant).command_shape)

    def _zeros(self, n):
        return jnp.zeros((n,), self.dtype)

    def _measured(self, y_flat):
        treedef = jax.tree_util.tree_structure(self.like)
        return jax.tree_util.tree_unflatten(treedef, [y_flat[i] for i in range(treedef.num_leaves)])

    # The two functions ------------------------------------------------------------------------------

    def init(self, y_flat, tree=None):
        """The controller's state at t = 0 from the measured plant state (integral zero)."""
        tree = tree or self._tree()
        y = self._measured(y_flat)
        x0 = self.plant.report_state(y, jnp.zeros((), self.dtype))
        return tree["controller"].init(x0)

    def update(self, state, y_flat, ref_flat, tree=None):
        """``(command after the limit, next controller state)`` at one control instant."""
        tree = tree or self._tree()
        ref = tuple(ref_flat[i] for i in range(ref_flat.shape[0]))
        return controller_step(
            tree["controller"], tree["actuator"], state, self._measured(y_flat), ref, tree["period"]
        )

    def traced(self):
        """``(init jaxpr, update jaxpr)`` of flat arguments:
        init(parameters, y) -> state leaves; update(parameters, state, y, ref) -> (command, state leaves)."""
        n_y, n_ref = len(self.interface.measurement), len(self.interface.reference)
        with _precision(self.precision):
            tree = self._tree()
            leaves, treedef = jax.tree_util.tree_flatten(tree)
            state0 = self.init(self._zeros(n_y))
            state_def = jax.tree_util.tree_structure(state0)
            shapes = [np.shape(leaf) for leaf in jax.tree_util.tree_leaves(state0)]

            def init_flat(params, y):
                state = self.init(y, jax.tree_util.tree_unflatten(treedef, params))
                return [jnp.ravel(leaf) for leaf in jax.tree_util.tree_leaves(state)]

            def update_flat(params, state_flat, y, ref):
                pieces, start = [], 0
                for shape in shapes:
                    size = int(np.prod(shape))
                    pieces.append(jnp.reshape(state_flat[start : start + size], shape))
                    start += size
                state = jax.tree_util.tree_unflatten(state_def, pieces)
                command, new = self.update(state, y, ref, jax.tree_util.tree_unflatten(treedef, params))
                return command, [jnp.ravel(leaf) for leaf in jax.tree_util.tree_leaves(new)]

            n_state = sum(int(np.prod(s)) for s in shapes)
            init_jaxpr = jax.make_jaxpr(init_flat)(leaves, self._zeros(n_y))
            update_jaxpr = jax.make_jaxpr(update_flat)(
                leaves, self._zeros(n_state), self._zeros(n_y), self._zeros(n_ref)
            )
        return init_jaxpr, update_jaxpr

    def replay(self, y0, ys, refs):
        """The program's own outputs over a sequence: ``(commands, states after each update)``
        from the measured ``ys`` (n x n_y) and references ``refs`` (n x n_ref), starting from
        ``init(y0)`` (numpy arrays, in the program's precision)."""
        with _precision(self.precision):
            tree = self._tree()
            state0 = self.init(jnp.asarray(y0, self.dtype), tree)

            def run(tree, state, ys, refs):
                def body(state, inputs):
                    y, ref = inputs
                    command, state = self.update(state, y, ref, tree)
                    flat = jnp.concatenate(
                        [jnp.zeros((0,), self.dtype)]
                        + [jnp.ravel(leaf) for leaf in jax.tree_util.tree_leaves(state)]
                    )
                    return state, (command, flat)

                return jax.lax.scan(body, state, (ys, refs))[1]

            # The parameters are arguments, as in a rollout: not constants for XLA to fold.
            commands, states = jax.jit(run)(
                tree, state0, jnp.asarray(ys, self.dtype), jnp.asarray(refs, self.dtype)
            )
            return np.asarray(commands), np.asarray(states)


def _precision(precision: str):
    """Trace and compute in float64 when asked (x64 switched on for the block)."""
    return jax.enable_x64(True) if precision == "float64" else contextlib.nullcontext()
