r"""The probability that a rollout fails, over a box: plain Monte Carlo with an exact binomial
interval, and cross-entropy importance sampling on the failure margin.

A rollout fails where its :func:`~hoopjax.sweeps.failure_margin` is positive (it diverged or lost
track). Over an :class:`~hoopjax.core.AbstractBox` (the image of the uniform unit cube) the
failure probability is :math:`p = P(\mu(z) > 0)`, ``z`` uniform in :math:`[0, 1]^d`.

**Monte Carlo.** ``n`` rollouts of the box's own draw (exactly ``hoopjax sweep``'s), ``k`` of
them failed: :math:`\hat p = k / n` with the Clopper-Pearson interval, the exact binomial one
(its coverage is at least the level for every ``p``; with ``k = 0`` its upper end, about
:math:`3.7 / n`, is the bound the samples give).

**Cross-entropy importance sampling** (Rubinstein and Kroese, *The Cross-Entropy Method*,
Springer 2004, ch. 3) in the standard normal space of the cube, :math:`z = \Phi(u)` with
:math:`u \sim N(0, I_d)` (so the box's density is the standard normal :math:`\varphi`). A
proposal :math:`q`, a mixture of up to ``CE_COMPONENTS`` Gaussians starting at
:math:`N(0, I)`, is moved toward the failure set level by level: draw ``samples`` points from
``q``, take the level :math:`\gamma = \min(0, \text{the } (1 - \rho) \text{ quantile of the
margins})`, and refit ``q`` to the points with :math:`\mu \ge \gamma` (the elite, a fraction
:math:`\rho` of the points), weighted by their likelihood ratios :math:`\varphi / q`, by
weighted expectation-maximization (:func:`fit_mixture`; the cross-entropy update of a mixture
family, Kurtz and Song, Structural Safety 42, 2013), each covariance's eigenvalues floored at
``CE_VARIANCE_FLOOR``. When :math:`\gamma = 0` the elite are failures and the levels stop; they
stop too where the threshold has not risen for ``CE_PATIENCE`` levels (a plateau of the
margin). A fresh draw of ``final`` points gives

.. math:: \hat p = \frac1N \sum_i w_i\,[\mu(z_i) > 0], \qquad
          w_i = \frac{\varphi(u_i)}{(1 - \alpha)\, q(u_i) + \alpha\, \varphi(u_i)} \le \frac1\alpha,

a share :math:`\alpha` = ``CE_DEFENSIVE`` of its points drawn from the box itself (defensive
importance sampling, Hesterberg, Technometrics 37, 1995: no weight exceeds :math:`1/\alpha`),
unbiased whatever ``q``. Its standard error is that of the mean of :math:`w_i [\mu_i > 0]`, and
its 95 % interval the normal one, given only where the final draw has at least
``CE_MIN_EFFECTIVE`` effective failures (:math:`(\sum w_i f_i)^2 / \sum w_i^2 f_i`; fewer
make the normal interval too narrow). Unbiased is not always right: a piece of the failure set
that no level came near is sampled only by the defensive share, rarely, so the estimate is then
usually low and its interval misses it; compare with Monte Carlo where the budget allows. The
draw's mean weight :math:`\frac1N \sum_i w_i` estimates :math:`\int \varphi = 1` whatever ``q``
(a check of the weights' computation). The *design point* is the failure nearest the origin of
``u`` among every point drawn, levels and final (the most likely one, in the sense of
first-order reliability methods).

Both are exact for any chunking and device count: the sweeps they run are, and the points are
drawn on the host from the seed (on every process of a multi-process run alike, given the same
numpy and BLAS).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from hoopjax.sweeps.defaults import CE_ELITE, CE_FINAL, CE_LEVELS, CE_SAMPLES, MC_ROLLOUTS

#: A confidence level's two-sided normal quantile (95 %).
Z95 = 1.959963984540054
#: Most components of the Gaussian-mixture proposal, its EM steps per level, the smallest share
#: of the weight a component keeps, and the levels without a rise of the threshold after which
#: the levels stop.
CE_COMPONENTS, CE_EM_ITERATIONS, CE_MIN_COMPONENT, CE_PATIENCE = 4, 30, 0.02, 3
#: Points per level below which the elite would be too few to fit a covariance (per coordinate).
CE_MIN_ELITE_PER_COORDINATE = 4
#: Effective failures in the final draw below which no normal interval is given.
CE_MIN_EFFECTIVE = 10
#: The share of the final draw taken from the box itself (defensive importance sampling): it
#: bounds every weight by 1 / share.
CE_DEFENSIVE = 0.1
#: Floor on the eigenvalues of each refitted covariance (in u; a standard deviation of 0.5): a
#: proposal narrower than the failure set's own spread gives weights with heavy tails and an
#: estimate biased low (measured on known answers: experiments/rare_failures.py).
CE_VARIANCE_FLOOR = 0.25


class Estimate(NamedTuple):
    """A failure-probability estimate: ``method`` ("monte_carlo" or "cross_entropy"), the
    estimate (None where the method gives none: see ``note``), its 95 % interval (None likewise),
    the rollouts it took, the failed rollouts (Monte Carlo: among them; cross entropy: in its final
    draw), and what else the method reports."""

    method: str
    estimate: float | None
    ci95: tuple | None
    rollouts: int
    failures: int
    details: dict

    def as_dict(self) -> dict:
        return {
            "method": self.method,
            "estimate": self.estimate,
            "ci95": None if self.ci95 is None else [float(v) for v in self.ci95],
            "rollouts": self.rollouts,
            "failures": self.failures,
            **self.details,
        }


def _continued_fraction(a: float, b: float, x: float) -> float:
    """The continued fraction of the incomplete beta function (modified Lentz; Press et al.,
    *Numerical Recipes*, 3rd ed., sec. 6.4), converged to 1e-15."""
    tiny = 1e-300
    c, d = 1.0, 1.0 - (a + b) * x / (a + 1.0)
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 100_000):
        for numerator in (
            m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m)),
            -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1)),
        ):
            d = 1.0 + numerator * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + numerator / c
            c = c if abs(c) > tiny else tiny
            h *= d * c
        if abs(d * c - 1.0) < 1e-15:
            return h
    raise ArithmeticError(
        f"the incomplete beta function's continued fraction did not converge (a={a}, b={b})"
    )


def regularized_beta(a: float, b: float, x: float) -> float:
    """I_x(a, b), the regularized incomplete beta function (the Beta(a, b) distribution's CDF)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    log_front = a * math.log(x) + b * math.log1p(-x) - (math.lgamma(a) + math.lgamma(b) - math.lgamma(a + b))
    if x < (a + 1.0) / (a + b + 2.0):
        return math.exp(log_front) * _continued_fraction(a, b, x) / a
    return 1.0 - math.exp(log_front) * _continued_fraction(b, a, 1.0 - x) / b


def _beta_quantile(q: float, a: float, b: float) -> float:
    """The ``q`` quantile of Beta(a, b), by bisection in log x to 1e-12 relative."""
    lo, hi = -745.0, 0.0
    while hi - lo > 1e-12:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if regularized_beta(a, b, math.exp(mid)) > q else (mid, hi)
    return math.exp(0.5 * (lo + hi))


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """The exact (Clopper-Pearson) interval of a binomial proportion, ``k`` successes in ``n``:
    the ``a / 2`` quantile of Beta(k, n - k + 1) and the ``1 - a / 2`` quantile of
    Beta(k + 1, n - k), a = 1 - level (``lo = 0`` for ``k = 0``, ``hi = 1`` for ``k = n``)."""
    if not (isinstance(n, (int, np.integer)) and n >= 1 and isinstance(k, (int, np.integer)) and 0 <= k <= n):
        raise ValueError(f"need integers 0 <= k <= n with n >= 1, got k = {k!r}, n = {n!r}")
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    tail = (1.0 - level) / 2.0
    lo = 0.0 if k == 0 else _beta_quantile(tail, k, n - k + 1)
    hi = 1.0 if k == n else _beta_quantile(1.0 - tail, k + 1, n - k)
    return lo, hi


def monte_carlo(failed) -> Estimate:
    """The plain Monte-Carlo estimate from the failure flags of independent draws of the box."""
    failed = np.asarray(failed, bool).ravel()
    n, k = failed.size, int(failed.sum())
    if n < 1:
        raise ValueError("Monte Carlo needs at least one rollout")
    lo, hi = clopper_pearson(k, n)
    details = {"interval": "Clopper-Pearson (exact binomial), two-sided 95 %"}
    if k == 0:
        details["note"] = f"no failure in {n} rollouts: P(fail) <= {hi:.3g} at 97.5 % confidence"
    return Estimate("monte_carlo", k / n, (lo, hi), n, k, details)


def _log_normal_density(u: np.ndarray, mean: np.ndarray, chol: np.ndarray) -> np.ndarray:
    """log N(u; mean, L L^T) for rows of ``u``."""
    y = np.linalg.solve(chol, (u - mean).T).T
    d = u.shape[1]
    return -0.5 * np.sum(y**2, axis=1) - np.sum(np.log(np.diag(chol))) - 0.5 * d * math.log(2 * math.pi)


class Mixture(NamedTuple):
    """A Gaussian mixture in u: component weights (K,), means (K, d), covariances (K, d, d)."""

    weights: np.ndarray
    means: np.ndarray
    covariances: np.ndarray

    @classmethod
    def standard(cls, d: int) -> Mixture:
        """N(0, I_d): the box itself."""
        return cls(np.ones(1), np.zeros((1, d)), np.eye(d)[None])

    def sample(self, rng: np.random.Generator, count: int) -> np.ndarray:
        counts = rng.multinomial(count, self.weights)
        parts = [
            m + rng.standard_normal((c, m.size)) @ np.linalg.cholesky(cov).T
            for c, m, cov in zip(counts, self.means, self.covariances, strict=True)
        ]
        return np.concatenate(parts)

    def log_density(self, u: np.ndarray) -> np.ndarray:
        terms = [
            math.log(w) + _log_normal_density(u, m, np.linalg.cholesky(cov))
            for w, m, cov in zip(self.weights, self.means, self.covariances, strict=True)
        ]
        return np.logaddexp.reduce(np.stack(terms), axis=0)

    def cube_means(self) -> np.ndarray:
        """Each component's mean mapped into the cube, ``Phi(mean)`` (K, d)."""
        return cube_point(self.means)


def cube_point(u) -> np.ndarray:
    """The cube point ``z = Phi(u)`` of a point (or rows of points) of the standard normal space."""
    return np.clip(0.5 * np.vectorize(math.erfc)(-np.asarray(u, np.float64) / math.sqrt(2.0)), 0.0, 1.0)


def _floored(covariance: np.ndarray) -> np.ndarray:
    values, vectors = np.linalg.eigh(covariance)
    return (vectors * np.maximum(values, CE_VARIANCE_FLOOR)) @ vectors.T


def fit_mixture(u: np.ndarray, w: np.ndarray, components: int, rng: np.random.Generator) -> Mixture:
    """The Gaussian mixture of at most ``components`` components fitted to the points ``u`` with
    weights ``w`` (summing to 1) by weighted expectation-maximization (``CE_EM_ITERATIONS``
    steps from a k-means++ seeding; the cross-entropy update for a mixture family, Kurtz and Song,
    Structural Safety 42, 2013), each covariance's eigenvalues floored at ``CE_VARIANCE_FLOOR``.
    A component is dropped when its share of the weight falls below ``CE_MIN_COMPONENT``."""
    n, d = u.shape
    k = max(1, min(components, n // (CE_MIN_ELITE_PER_COORDINATE * (d + 1))))
    centres = [u[rng.choice(n, p=w)]]
    while len(centres) < k:
        spread = w * np.min([np.sum((u - c) ** 2, axis=1) for c in centres], axis=0)
        if spread.sum() <= 0:
            break
        centres.append(u[rng.choice(n, p=spread / spread.sum())])
    mean = w @ u
    overall = _floored(((u - mean).T * w) @ (u - mean))
    mixture = Mixture(
        np.full(len(centres), 1 / len(centres)), np.array(centres), np.stack([overall] * len(centres))
    )
    for _ in range(CE_EM_ITERATIONS):
        log_r = np.stack(
            [
                math.log(pi) + _log_normal_density(u, m, np.linalg.cholesky(c))
                for pi, m, c in zip(*mixture, strict=True)
            ],
            axis=1,
        )
        r = np.exp(log_r - np.logaddexp.reduce(log_r, axis=1, keepdims=True)) * w[:, None]
        share = r.sum(axis=0)
        keep = share >= CE_MIN_COMPONENT
        r, share = r[:, keep], share[keep]
        means = (r.T @ u) / share[:, None]
        covariances = np.stack(
            [_floored(((u - m).T * r[:, j]) @ (u - m) / share[j]) for j, m in enumerate(means)]
        )
        mixture = Mixture(share / share.sum(), means, covariances)
    return mixture


class CrossEntropyLevel(NamedTuple):
    """One level: its margin threshold, the proposal it drew from (a :class:`Mixture` in u) and the
    failures among its points."""

    threshold: float
    proposal: Mixture
    failures: int


class CrossEntropyResult(NamedTuple):
    """The estimate, the levels, the design point (a cube point, or None where no point failed;
    its margin is ``estimate.details["design_margin"]``) and the last proposal (in u)."""

    estimate: Estimate
    levels: list
    design_point: np.ndarray | None
    proposal: Mixture


#: Margins above this count as this in the levels' quantiles (a non-finite run's is +inf; every
#: other margin is at most 1).
_MARGIN_CAP = 2.0


def cross_entropy(
    margin_of: Callable[[np.ndarray], np.ndarray],
    dimension: int,
    *,
    samples: int = CE_SAMPLES,
    final: int = CE_FINAL,
    elite: float = CE_ELITE,
    levels: int = CE_LEVELS,
    components: int = CE_COMPONENTS,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
) -> CrossEntropyResult:
    """Cross-entropy importance sampling of P(margin > 0) for ``z`` uniform in the unit cube
    (see the module). ``margin_of(z)``: the margins of the rows of ``z`` (``(n, dimension)``, in
    the cube), a numpy array; called once per level and once for the final draw."""
    check_cross_entropy(dimension, samples=samples, final=final, elite=elite, levels=levels)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x2C3E]))
    d = dimension
    proposal = Mixture.standard(d)
    history: list[CrossEntropyLevel] = []
    design, rollouts, reached, stalled = None, 0, False, False

    def draw(count, defensive=0.0):
        """``count`` points from the proposal, a share ``defensive`` of them from the box's own
        N(0, I); their margins (NaN, a failed run, as +inf) and log weights against that mixture."""
        n_box = round(defensive * count)
        u = np.concatenate([proposal.sample(rng, count - n_box), rng.standard_normal((n_box, d))])
        g = np.asarray(margin_of(cube_point(u)), np.float64)
        if g.shape != (count,):
            raise ValueError(f"margin_of returned shape {g.shape} for {count} points")
        g = np.where(np.isnan(g), np.inf, g)
        log_box = -0.5 * np.sum(u**2, axis=1) - 0.5 * d * math.log(2 * math.pi)
        log_q = proposal.log_density(u)
        share = n_box / count
        log_mixture = np.logaddexp(math.log1p(-share) + log_q, math.log(share) + log_box) if n_box else log_q
        return u, g, log_box - log_mixture

    def nearest_failure(u, g, best):
        """(u, margin) of the failure nearest the origin among ``u`` and ``best``."""
        failed = g > 0
        if not failed.any():
            return best
        i = np.argmin(np.where(failed, np.sum(u**2, axis=1), np.inf))
        return (u[i], g[i]) if best is None or u[i] @ u[i] < best[0] @ best[0] else best

    for level in range(levels):
        u, g, log_w = draw(samples)
        rollouts += samples
        design = nearest_failure(u, g, design)
        threshold = min(0.0, float(np.quantile(np.minimum(g, _MARGIN_CAP), 1.0 - elite)))
        failures = int((g > 0).sum())
        history.append(CrossEntropyLevel(threshold, proposal, failures))
        if progress is not None:
            progress(f"level {level + 1}: margin threshold {threshold:.4g}, {failures} failures")
        # At the failure level the elite are the failures (or, where a tenth of the margins sit
        # exactly at 0 and none above, those at 0).
        chosen = g > 0 if threshold >= 0.0 and failures else g >= threshold
        w = np.exp(log_w[chosen] - log_w[chosen].max())
        proposal = fit_mixture(u[chosen], w / w.sum(), components, rng)
        if threshold >= 0.0:
            reached = True
            break
        # A margin flat over the elite (a plateau) moves no level: stop, and estimate from here.
        if len(history) > CE_PATIENCE and threshold <= history[-1 - CE_PATIENCE].threshold:
            stalled = True
            break

    u, g, log_w = draw(final, CE_DEFENSIVE)
    rollouts += final
    design = nearest_failure(u, g, design)
    failed = g > 0
    weights = np.exp(log_w)
    contribution = weights * failed
    estimate = float(contribution.mean())
    std_error = float(contribution.std(ddof=1) / math.sqrt(final))
    effective = float(contribution.sum() ** 2 / np.sum(contribution**2)) if failed.any() else 0.0
    details = {
        "levels": len(history),
        "samples_per_level": samples,
        "final_samples": final,
        "elite_fraction": elite,
        "reached_failure": reached,
        "stalled": stalled,
        "components": len(proposal.weights),
        "std_error": std_error,
        "relative_std_error": std_error / estimate if estimate > 0 else None,
        "effective_failures": effective,
        "weight_mean": float(weights.mean()),
        "weight_mean_std_error": float(weights.std(ddof=1) / math.sqrt(final)),
        "interval": "normal, estimate +- 1.96 standard errors of the weighted mean",
    }
    ci = None
    if effective >= CE_MIN_EFFECTIVE:
        ci = (max(0.0, estimate - Z95 * std_error), estimate + Z95 * std_error)
    elif failed.any():
        details["note"] = (
            f"{effective:.3g} effective failures in the final draw, below {CE_MIN_EFFECTIVE}: too few for an "
            "interval; raise the final samples, or see the Monte-Carlo interval"
        )
    else:
        estimate = None
        details["note"] = (
            f"no failure among the final {final} points"
            + ("" if reached else f" (the levels reached no failure in {len(history)})")
            + ": no estimate; see the Monte-Carlo bound"
        )
    design_point = None
    if design is not None:
        details["design_margin"] = float(min(design[1], _MARGIN_CAP))
        design_point = cube_point(design[0])
    result = Estimate("cross_entropy", estimate, ci, rollouts, int(failed.sum()), details)
    return CrossEntropyResult(result, history, design_point, proposal)


def check_cross_entropy(dimension: int, *, samples: int, final: int, elite: float, levels: int) -> None:
    """ValueError unless the cross-entropy settings can work: enough elite points per level to fit a
    ``dimension``-dimensional covariance, enough final points for the box's own share to hold one,
    an elite fraction in (0, 0.5], and points that fit in memory."""
    from hoopjax._validate import require_memory

    if not (isinstance(dimension, int) and dimension >= 1):
        raise ValueError(f"dimension must be a positive integer, got {dimension!r}")
    if not 0 < elite <= 0.5:
        raise ValueError(f"the elite fraction must be in (0, 0.5], got {elite!r}")
    need = math.ceil(CE_MIN_ELITE_PER_COORDINATE * (dimension + 1) / elite)
    defensive = math.ceil(1 / CE_DEFENSIVE)  # at least one point from the box itself
    checks = (
        ("samples per level", samples, need),
        ("final samples", final, defensive),
        ("levels", levels, 1),
    )
    for name, value, low in checks:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not low <= value < 2**31:
            why = f" (an elite of {elite:g} x samples fits a {dimension}-D covariance)" if low == need else ""
            raise ValueError(
                f"cross entropy: {name} must be an integer from {low} to 2^31 - 1{why}, got {value!r}"
            )
    # The points, their margins and weights (float64), and the sweep's own results, per point.
    require_memory(
        max(samples, final) * (8 * (4 * dimension + 4) + 3 * 40 * 8),
        f"cross entropy with {max(samples, final)} points a draw",
        "draw fewer points",
    )


#: The seed stride between the sweeps of one estimate (their sensor-noise streams differ).
STAGE_SEED_STRIDE = 1_000_003


def failure_probability(
    box,
    *,
    monte_carlo_rollouts: int | None = MC_ROLLOUTS,
    cross_entropy_samples: int | None = CE_SAMPLES,
    cross_entropy_final: int = CE_FINAL,
    elite: float = CE_ELITE,
    levels: int = CE_LEVELS,
    components: int = CE_COMPONENTS,
    seed: int = 0,
    progress: bool = False,
    **sweep_options,
) -> dict:
    """P(fail) over ``box`` (an :class:`~hoopjax.core.AbstractBox`) by the methods asked for: plain
    Monte Carlo of ``monte_carlo_rollouts`` draws (the rollouts ``hoopjax sweep --seed SEED``
    runs) and cross-entropy importance sampling with ``cross_entropy_samples`` points per level
    (None: skip a method) and a proposal of at most ``components`` Gaussians. ``sweep_options``
    go to every :func:`~hoopjax.sweeps.sweep` (the controller or gains, reference, hardware, T,
    dt, criteria, dtype, devices, chunk).

    Returns ``{"estimates": [Estimate, ...], "levels": [CrossEntropyLevel, ...], "design_point":
    cube point or None, "proposal": the last cross-entropy proposal (a Mixture in u) or None}``.
    """
    from hoopjax.core import AbstractBox
    from hoopjax.sweeps._sweep import sweep

    if not isinstance(box, AbstractBox):
        raise ValueError(
            f"a failure probability needs a box with unit-cube coordinates (an AbstractBox); "
            f"{type(box).__name__} has none"
        )
    if not box.has_volume:
        raise ValueError("the box has no volume (every range is a single value): nothing is uncertain")
    if monte_carlo_rollouts is None and cross_entropy_samples is None:
        raise ValueError("ask for at least one method (Monte-Carlo rollouts or cross-entropy samples)")
    if monte_carlo_rollouts is not None and (
        isinstance(monte_carlo_rollouts, bool) or not isinstance(monte_carlo_rollouts, (int, np.integer))
        or monte_carlo_rollouts < 1
    ):  # fmt: skip
        raise ValueError(f"Monte-Carlo rollouts must be a positive integer, got {monte_carlo_rollouts!r}")
    if cross_entropy_samples is not None:
        check_cross_entropy(
            box.dimension,
            samples=cross_entropy_samples,
            final=cross_entropy_final,
            elite=elite,
            levels=levels,
        )
    estimates, history, design, proposal = [], [], None, None
    if monte_carlo_rollouts is not None:
        result = sweep(box, n=int(monte_carlo_rollouts), seed=seed, progress=progress, **sweep_options)
        estimates.append(monte_carlo(result.metrics["margin"] > 0))
    if cross_entropy_samples is not None:
        stage = iter(range(1, 10**6))

        def margin_of(z):
            stage_seed = (seed + STAGE_SEED_STRIDE * next(stage)) % 2**63
            return sweep(box, points=z, seed=stage_seed, progress=False, **sweep_options).metrics["margin"]

        report = None
        if progress:
            from tqdm.auto import tqdm

            report = lambda line: tqdm.write(f"cross entropy: {line}")  # noqa: E731
        result = cross_entropy(
            margin_of, box.dimension, samples=cross_entropy_samples, final=cross_entropy_final,
            elite=elite, levels=levels, components=components, seed=seed, progress=report,
        )  # fmt: skip
        estimates.append(result.estimate)
        history, design, proposal = result.levels, result.design_point, result.proposal
    return {"estimates": estimates, "levels": history, "design_point": design, "proposal": proposal}
