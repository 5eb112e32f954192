r"""Excitation design: the command sequence that tells the most about the chosen parameters.

A command sequence ``u`` played open loop from rest, sampled at ``rate`` and held, predicts the
measured channels ``y(t_k; c)``; with channel noise ``sigma_j`` its Fisher information about the
parameter coordinates ``c`` (:mod:`._parameters`) is

.. math:: F(u) = \sum_{k, j} \frac{1}{\sigma_j^2}\,
          \frac{\partial y_j(t_k)}{\partial c}\,\frac{\partial y_j(t_k)}{\partial c}^{\!\top},

and the predicted standard error of ``c_i`` from one such log is ``sqrt((F^{-1})_{ii})`` (for a
positive parameter, a relative error). The design maximizes ``log det F`` (D-optimal), with the
command ``u(t) = tau_max tanh(s(t))`` within the torque limit, ``s`` a multisine
``sum_k a_k sin(2 pi f_k t) + b_k cos(2 pi f_k t)`` over ``harmonics`` frequencies spaced
evenly from 0.3 to 5 Hz (zero mean, so that the robot rolls back and forth rather than away:
the pendulum's own frequency is about 1 Hz), and a penalty on the travel beyond ``travel_limit``:

.. math:: J(s) = \log\det F(u) - w \,\frac{1}{K}\sum_k \max(0, |o(t_k)| / L - 1)^2,

by Adam through the simulator (``jax.grad`` of the forward-mode sensitivities). A chirp and a
pseudo-random binary sequence of the same amplitude are scored the same way for comparison.
"""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np

from hoopjax.core import held_response
from hoopjax.identify._parameters import with_coordinates

#: Weight ``w`` of the travel penalty.
TRAVEL_WEIGHT = 100.0


def _predict(system, parameters, channels, coordinates, x0, commands, durations, substeps):
    system = with_coordinates(system, parameters, coordinates)
    states = held_response(system, x0, commands, durations, substeps)
    reported = system.plant.report_state(states, 0.0)
    return jnp.stack([getattr(reported, c) for c in channels], -1), system.plant.output(states)


@functools.partial(jax.jit, static_argnames=("parameters", "channels", "substeps"))
def information(system, parameters, channels, sigma, x0, commands, durations, substeps: int):
    """``(F, travel)``: the Fisher information of one open-loop log of ``commands`` held over
    ``durations`` from the plant state ``x0``, and the output (m) at every row."""
    from hoopjax._pytree import get_at

    c0 = jnp.stack([p.coordinate(get_at(system, p.path) / p.factor) for p in parameters])

    def predicted(c):
        return _predict(system, parameters, channels, c, x0, commands, durations, substeps)

    # vmap over the tangents alone: the primal runs once.
    (_, travel), (dy, _) = jax.vmap(lambda t: jax.jvp(predicted, (c0,), (t,)), out_axes=((None, None), 0))(
        jnp.eye(c0.shape[0], dtype=c0.dtype)
    )  # dy: (n_p, K, C)
    weighted = dy / jnp.asarray(sigma)
    F = jnp.einsum("ikc,jkc->ij", weighted, weighted)
    return F, travel


#: Hz, the band of the multisine.
LOWEST_FREQUENCY, HIGHEST_FREQUENCY = 0.3, 5.0


def multisine(coefficients, rows: int, rate: float, torque_limit: float):
    """``tau_max tanh(sum_k a_k sin(2 pi f_k t) + b_k cos(2 pi f_k t))`` at ``rows`` rows of
    ``1 / rate`` s; ``coefficients``: ``(a_1..a_K, b_1..b_K)``."""
    K = coefficients.shape[0] // 2
    f = jnp.linspace(LOWEST_FREQUENCY, HIGHEST_FREQUENCY, K)
    phase = 2 * jnp.pi * f[:, None] * (jnp.arange(rows) / rate)[None, :]
    s = coefficients[:K] @ jnp.sin(phase) + coefficients[K:] @ jnp.cos(phase)
    return torque_limit * jnp.tanh(s)


def chirp(rows: int, rate: float, amplitude: float, f0: float = 0.1, f1: float = 5.0) -> np.ndarray:
    """``amplitude sin(2 pi (f0 t + (f1 - f0) t^2 / (2 T)))``: a linear sweep from f0 to f1 Hz."""
    t = np.arange(rows) / rate
    T = rows / rate
    return amplitude * np.sin(2 * np.pi * (f0 * t + (f1 - f0) * t**2 / (2 * T)))


def prbs(rows: int, rate: float, amplitude: float, seed: int = 0, hold: float = 0.2) -> np.ndarray:
    """``+-amplitude``, each sign random and held for ``hold`` seconds."""
    per = max(1, round(hold * rate))
    signs = np.random.default_rng(seed).choice([-1.0, 1.0], size=math.ceil(rows / per))
    return amplitude * np.repeat(signs, per)[:rows]


def predicted_errors(F) -> np.ndarray:
    """``sqrt(diag(F^{-1}))``: each coordinate's standard error from one log (inf where F is
    singular)."""
    F = np.asarray(F, float)
    try:
        return np.sqrt(np.maximum(np.diag(np.linalg.inv(F)), 0.0))
    except np.linalg.LinAlgError:
        return np.full(F.shape[0], np.inf)


def design(
    system,
    parameters,
    channels,
    sigma,
    x0,
    *,
    rows: int,
    rate: float,
    torque_limit: float,
    travel_limit: float,
    harmonics: int = 20,
    iterations: int = 150,
    learning_rate: float = 0.05,
    seed: int = 0,
    substeps: int = 1,
    on_iteration=None,
):
    """``(commands, history, within_travel)``: the D-optimal command sequence (N m, one per row:
    the best iterate within the travel limit, else the last), the ``log det F`` and travel of
    every iteration, and whether any iterate kept within the travel limit."""
    import optax

    durations = jnp.full((rows,), 1.0 / rate)

    def objective(s):
        u = multisine(s, rows, rate, torque_limit)
        F, travel = information(system, parameters, channels, sigma, x0, u, durations, substeps)
        _, logdet = jnp.linalg.slogdet(F + 1e-12 * jnp.trace(F) * jnp.eye(F.shape[0]))
        excess = jnp.maximum(jnp.abs(travel) / travel_limit - 1.0, 0.0)
        return -(logdet - TRAVEL_WEIGHT * jnp.mean(excess**2)), (logdet, jnp.max(jnp.abs(travel)))

    step = jax.jit(jax.value_and_grad(objective, has_aux=True))
    optimizer = optax.adam(learning_rate)
    s = jnp.asarray(np.random.default_rng(seed).normal(0.0, 1.0 / math.sqrt(harmonics), 2 * harmonics))
    state = optimizer.init(s)
    best, best_value, history = s, -jnp.inf, []
    for i in range(iterations):
        (value, (logdet, travel)), grad = step(s)
        ok = bool(jnp.isfinite(value)) and bool(jnp.all(jnp.isfinite(grad)))
        history.append({"iteration": i, "log_det": float(logdet), "max_travel": float(travel)})
        if ok and float(travel) <= travel_limit and float(logdet) > best_value:
            best, best_value = s, float(logdet)
        if on_iteration is not None:
            on_iteration(i, float(logdet), float(travel))
        if not ok:
            break
        updates, state = optimizer.update(grad, state)
        s = optax.apply_updates(s, updates)
    within = best_value > -jnp.inf
    return np.asarray(multisine(best if within else s, rows, rate, torque_limit)), history, bool(within)
