r"""Identification by multiple shooting: weighted least squares of logged channels against the
simulator under the logged commands, Levenberg–Marquardt with exact forward-mode Jacobians.

Unknowns: the parameter coordinates ``c`` (:mod:`._parameters`) and each segment's initial plant
state ``x_s`` (:mod:`._segments`). Residuals, with ``sigma_j`` channel ``j``'s noise and
``w`` the continuity weight:

.. math::

    r_{s,k,j} = \frac{y_j(t_{s,k}) - h_j\big(\phi_{s}(t_{s,k}; c, x_s)\big)}{\sigma_j},
    \qquad d_s = w\,\frac{\phi_s(t_{b_s}; c, x_s) - x_{s+1}}{\sigma_x}

where ``phi_s`` is the plant's flow from ``x_s`` under the held commands
(:func:`hoopjax.core.held_response`) and ``h_j`` reads channel ``j`` off the plant's reported
state. The continuity defects ``d_s`` tie each segment's end to the next one's start
(a penalty with ``w`` = :data:`CONTINUITY_WEIGHT`: a defect of ``sigma_x / w`` costs as much as
one residual of one noise standard deviation). The Jacobian of each segment's residuals and end
state with respect to ``(c, x_s)`` is one forward-mode pass with ``len(c) + len(x_s)`` tangents
(``vmap`` of ``jax.jvp`` over the tangents alone, so that the primal runs once), batched over the
segments of every log with ``vmap``; the normal equations
are assembled block by block on the host and solved in float64.

Levenberg–Marquardt: ``(A + mu diag A) delta = -g`` with ``A = J^T J``, ``g = J^T r``;
Nielsen's update of ``mu``; a trial whose simulation is not finite is rejected like one that
raises the cost.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hoopjax.core import held_response
from hoopjax.identify._parameters import Parameter, with_coordinates
from hoopjax.identify._segments import Segments

#: Continuity weight ``w`` of the defects between segments.
CONTINUITY_WEIGHT = 30.0
#: Cost decrease (the cost is in units of the noise variance) below which the fit has converged:
#: a further decrease of 1e-6 would move the estimates by about 1e-3 of their standard errors.
COST_TOLERANCE = 1e-6
#: Iterations at most per fit.
MAX_ITERATIONS = 200


def _segment(system, template, parameters, channels, substeps, coordinates, x_flat, commands, durations):
    """(predicted channels ``(K + 1, C)``, end state) of one segment."""
    from jax.flatten_util import ravel_pytree

    unravel = ravel_pytree(template)[1]
    system = with_coordinates(system, parameters, coordinates)
    x = unravel(x_flat)
    states = held_response(system, x, commands, durations, substeps)
    every = jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a[None], b]), x, states)
    reported = system.plant.report_state(every, 0.0)
    predicted = jnp.stack([getattr(reported, c) for c in channels], -1)
    end = ravel_pytree(jax.tree_util.tree_map(lambda a: a[-1], states))[0]
    return predicted, end


@functools.partial(jax.jit, static_argnames=("parameters", "channels", "substeps", "jacobian"))
def _evaluate(
    system, template, coordinates, X, commands, durations, *, parameters, channels, substeps, jacobian
):
    """Every segment's prediction (and, with ``jacobian``, its tangents along each unknown of
    the segment: ``(S, n, K + 1, C)`` and ``(S, n, n_x)``), one program for every fit of a shape."""
    model = functools.partial(_segment, system, template, parameters, channels, substeps)
    n_p = coordinates.shape[0]

    def one(x_flat, u, h):
        if not jacobian:
            return model(coordinates, x_flat, u, h)

        def f(v):
            return model(v[:n_p], v[n_p:], u, h)

        v = jnp.concatenate([coordinates, x_flat])
        # vmap over the tangents alone: the primal, which does not depend on them, runs once.
        return jax.vmap(lambda t: jax.jvp(f, (v,), (t,)), out_axes=(None, 0))(
            jnp.eye(v.shape[0], dtype=v.dtype)
        )

    return jax.vmap(one)(X, commands, durations)


def _over_devices(*arrays):
    """``arrays`` split along their leading (segment) axis over every device of this
    single-process run, when the segments divide evenly (otherwise as they are): XLA then
    partitions the vmapped segments, each device predicting its own."""
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    devices = jax.devices()
    if jax.process_count() != 1 or len(devices) == 1 or arrays[0].shape[0] % len(devices):
        return arrays
    sharding = NamedSharding(Mesh(np.array(devices), ("segments",)), PartitionSpec("segments"))
    return tuple(jax.device_put(a, sharding) for a in arrays)


@dataclasses.dataclass(frozen=True, eq=False)
class ShootingProblem:
    """The residuals and Jacobians of one identification: ``system`` (a closed loop whose plant,
    actuator and friction are the robot's; its controller is not used), the ``parameters``
    estimated, the measured ``channels`` (fields of the plant's reported state), the
    ``segments``, the RK4 ``substeps`` per log interval and a plant state ``template`` (for its
    structure). Every problem of the same shapes shares one compiled program."""

    system: Any
    parameters: tuple[Parameter, ...]
    channels: tuple[str, ...]
    segments: Segments
    substeps: int
    template: Any

    @property
    def state_size(self) -> int:
        return sum(int(np.size(leaf)) for leaf in jax.tree_util.tree_leaves(self.template))

    @property
    def size(self) -> int:
        """The number of unknowns: parameters and every segment's initial state."""
        return len(self.parameters) + self.segments.count * self.state_size

    @functools.cached_property
    def _placed_segments(self):
        """The segments' commands and durations, placed on the devices once for every iteration."""
        return _over_devices(self.segments.commands, self.segments.durations)

    def _run(self, z, jacobian: bool):
        c, X = self.split(z)
        (X,) = _over_devices(jnp.asarray(X))
        commands, durations = self._placed_segments
        return _evaluate(
            self.system,
            self.template,
            jnp.asarray(c),
            X,
            commands,
            durations,
            parameters=self.parameters,
            channels=self.channels,
            substeps=self.substeps,
            jacobian=jacobian,
        )

    # Residuals ---------------------------------------------------------------------------

    def split(self, z):
        n_p = len(self.parameters)
        return z[:n_p], z[n_p:].reshape(self.segments.count, self.state_size)

    def predict(self, z):
        """(predicted channels ``(S, K + 1, C)``, end states ``(S, n_x)``) at unknowns ``z``."""
        predicted, end = self._run(z, jacobian=False)
        return np.asarray(predicted), np.asarray(end)

    def residuals(self, z, sigma, state_scale):
        """(data residuals ``(S, K + 1, C)``, continuity defects ``(S - 1', n_x)``), weighted."""
        predicted, end = self.predict(z)
        return self._weighted(z, predicted, end, sigma, state_scale)

    def _weighted(self, z, predicted, end, sigma, state_scale):
        seg = self.segments
        r = (seg.measured - predicted) * seg.weight / sigma
        _, X = self.split(z)
        links = np.flatnonzero(seg.continued)
        d = CONTINUITY_WEIGHT * (end[links] - X[links + 1]) / state_scale
        return r, d

    def normal_equations(self, z, sigma, state_scale):
        """``(cost, A, g, data residuals)``: ``cost = |r|^2 / 2`` (data and continuity),
        ``A = J^T J`` and ``g = J^T r`` over every unknown, assembled block by block."""
        seg = self.segments
        (predicted, end), (dy, dend) = self._run(z, jacobian=True)
        predicted, end, dy, dend = map(np.asarray, (predicted, end, dy, dend))
        r, d = self._weighted(z, predicted, end, sigma, state_scale)
        n_p, n_x, S = len(self.parameters), self.state_size, seg.count
        N = self.size
        A = np.zeros((N, N))
        g = np.zeros(N)
        w = seg.weight / sigma  # d r / d(prediction) = -w
        for s in range(S):
            cols = np.r_[0:n_p, n_p + s * n_x : n_p + (s + 1) * n_x]
            J = -(dy[s] * w[s]).reshape(dy.shape[1], -1).T  # (rows, n_p + n_x)
            A[np.ix_(cols, cols)] += J.T @ J
            g[cols] += J.T @ r[s].ravel()
        scale = CONTINUITY_WEIGHT / state_scale
        for i, s in enumerate(np.flatnonzero(seg.continued)):
            cols = np.r_[0:n_p, n_p + s * n_x : n_p + (s + 2) * n_x]
            J = np.concatenate([dend[s].T, -np.eye(n_x)], axis=1) * scale[:, None]
            A[np.ix_(cols, cols)] += J.T @ J
            g[cols] += J.T @ d[i]
        cost = 0.5 * (float(np.sum(r**2)) + float(np.sum(d**2)))
        return cost, A, g, r

    def cost(self, z, sigma, state_scale) -> float:
        r, d = self.residuals(z, sigma, state_scale)
        value = 0.5 * (float(np.sum(r**2)) + float(np.sum(d**2)))
        return value if math.isfinite(value) else math.inf


@dataclasses.dataclass(frozen=True)
class LMResult:
    """The end of one Levenberg–Marquardt run: unknowns ``z``, ``cost``, ``iterations``, and
    whether it ``converged`` (a cost decrease below :data:`COST_TOLERANCE`)."""

    z: np.ndarray
    cost: float
    iterations: int
    converged: bool


def levenberg_marquardt(
    problem: ShootingProblem, z0, sigma, state_scale, held=(), max_iterations=None, on_iteration=None
) -> LMResult:
    """Minimize the problem's cost from ``z0``; the parameters at indices ``held`` stay where
    they are."""
    max_iterations = MAX_ITERATIONS if max_iterations is None else max_iterations
    z = np.array(z0, float)
    free = np.ones(problem.size, bool)
    free[list(held)] = False
    cost, A, g, _ = problem.normal_equations(z, sigma, state_scale)
    if not math.isfinite(cost):
        return LMResult(z, math.inf, 0, False)
    mu, nu = 1e-3, 2.0
    converged = False
    iterations = 0
    for iterations in range(1, max_iterations + 1):
        Af, gf = A[np.ix_(free, free)], g[free]
        diagonal = np.maximum(np.diag(Af), 1e-12 * max(1.0, float(np.max(np.diag(Af)))))
        try:
            step = np.linalg.solve(Af + mu * np.diag(diagonal), -gf)
        except np.linalg.LinAlgError:
            mu *= nu
            nu *= 2
            continue
        trial = z.copy()
        trial[free] += step
        new_cost = problem.cost(trial, sigma, state_scale)
        predicted = -(step @ gf) - 0.5 * step @ Af @ step
        rho = (cost - new_cost) / predicted if predicted > 0 else -1.0
        if rho > 0 and math.isfinite(new_cost):
            decrease = cost - new_cost
            z = trial
            cost, A, g, _ = problem.normal_equations(z, sigma, state_scale)
            mu *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
            nu = 2.0
            if on_iteration is not None:
                on_iteration(iterations, cost)
            if decrease <= COST_TOLERANCE:
                converged = True
                break
        else:
            mu *= nu
            nu *= 2.0
            if mu > 1e16:
                converged = True  # no step lowers the cost: a minimum to working precision
                break
    return LMResult(z, cost, iterations, converged)
