r"""Training-gradient estimators for a chaotic closed loop: clipped, windowed and smoothed.

Where the actuator keeps swinging, the sensitivity of a 40-s cost to the gains
grows exponentially along the rollout, and per-rollout gradients are
heavy-tailed (docs/tuning.md). Three remedies, each behind one call
``estimator(objective, u, batch, key, weights) -> RobustGradient``:

``clipped``
    exact per-rollout gradients (forward or reverse mode) through the whole
    horizon, each clipped to ``clip_factor`` times the batch's median norm
    (:func:`tuning.objective.robust_gradient`).
``windowed``
    the same, with the state's sensitivity cut every ``window`` seconds
    (``rollout(gradient_window=...)``): each window's cost is differentiated
    with respect to the gains for the state it started from, taken as given.
    The sensitivity can then grow over one window only, at the price of a bias:
    what the gains do to later windows through the state is ignored.
``smoothed``
    the gradient of the Gaussian-smoothed cost
    :math:`J_\sigma(u) = E_\varepsilon J(u + \sigma\varepsilon)` by antithetic
    differences, one draw per rollout:

    .. math:: \hat g = \frac1n \sum_i
              \frac{J_i(u + \sigma\varepsilon_i) - J_i(u - \sigma\varepsilon_i)}{2\sigma}\,\varepsilon_i,
              \qquad \varepsilon_i \sim N(0, I_3)

    in the unconstrained coordinates ``u`` of :class:`tuning.feasible.FeasibleGains`
    (randomized smoothing; zeroth-order, so a rollout that crosses into
    divergence between ``u - sigma eps`` and ``u + sigma eps`` steers it, and no
    sensitivity is propagated at all). Three forward rollouts per sample (the
    loss at ``u`` itself is evaluated too, for the best-iterate record).
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp

from tuning.config import GRADIENTS, TuneConfig
from tuning.objective import Objective, RobustGradient, robust_gradient, rollout_cost


@dataclasses.dataclass(frozen=True)
class GradientEstimator:
    """Static description of a gradient estimator (hashable: part of the jit key)."""

    kind: str = TuneConfig.gradient
    mode: str = TuneConfig.grad  #: autodiff mode of clipped and windowed
    clip_factor: float = TuneConfig.clip_factor  #: clipped, windowed: norm cap, x the batch median
    window: float = TuneConfig.window  #: windowed: s between sensitivity cuts
    sigma: float = TuneConfig.sigma  #: smoothed: perturbation scale in the unconstrained coordinates

    def __post_init__(self):
        if self.kind not in GRADIENTS:
            raise ValueError(f"gradient must be one of {', '.join(GRADIENTS)}, got {self.kind!r}")
        for name in ("clip_factor", "window", "sigma"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be positive and finite, got {value!r}")

    def __call__(self, objective: Objective, u, batch, key, weights=None) -> RobustGradient:
        if self.kind == "clipped":
            return robust_gradient(objective, u, batch, self.mode, self.clip_factor, weights)
        if self.kind == "windowed":
            windowed = dataclasses.replace(objective, gradient_window=self.window)
            return robust_gradient(windowed, u, batch, self.mode, self.clip_factor, weights)
        return smoothed_gradient(objective, u, batch, key, self.sigma, weights)


def smoothed_gradient(objective: Objective, u, batch, key, sigma: float, weights=None) -> RobustGradient:
    """The antithetic estimate of the smoothed cost's gradient (see the module), as a
    :class:`RobustGradient`: ``loss`` is the batch mean at ``u``, ``masked`` the rollouts
    whose difference was not finite (dropped), ``median_norm`` the median per-rollout norm."""
    n = batch.size
    # Drawn in the rollouts' precision, whatever the iterate's: the same perturbations for a
    # float32 run whether or not float64 is enabled in the process.
    eps = jax.random.normal(key, (n, jnp.shape(u)[0]), batch.dtype)
    eps = eps.astype(jnp.result_type(u))
    points = jnp.stack([jnp.broadcast_to(u, eps.shape), u + sigma * eps, u - sigma * eps])
    # An outer vmap over the three points keeps the batch axis, and its split over the devices.
    per_sample = jax.vmap(lambda v, s, k: rollout_cost(objective, v, s, key=k, weights=weights)[0])
    centre, plus, minus = jax.vmap(lambda p: per_sample(p, batch.cases, batch.keys))(points)
    slope = (plus - minus) / (2.0 * sigma)
    finite = jnp.isfinite(slope)
    per_rollout = jnp.where(finite, slope, 0.0)[:, None] * eps
    return RobustGradient(
        loss=jnp.mean(centre),
        grad=jnp.sum(per_rollout, axis=0) / n,
        masked=jnp.sum(~finite),
        clipped=jnp.zeros((), jnp.int32),
        median_norm=jnp.median(jnp.linalg.norm(per_rollout, axis=1)),
    )


def estimator_for(config) -> GradientEstimator:
    """The estimator a :class:`tuning.config.TuneConfig` asks for; settings that do not apply to
    its kind keep their defaults, so that they do not make another compiled step."""
    d = GradientEstimator(kind=config.gradient)
    autodiff = config.gradient != "smoothed"
    return GradientEstimator(
        kind=config.gradient,
        mode=config.grad if autodiff else d.mode,
        clip_factor=float(config.clip_factor) if autodiff else d.clip_factor,
        window=float(config.window) if config.gradient == "windowed" else d.window,
        sigma=float(config.sigma) if not autodiff else d.sigma,
    )


__all__ = ["GradientEstimator", "estimator_for", "smoothed_gradient"]
