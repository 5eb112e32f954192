r"""A robot's parameters from its logs, with their uncertainty and what the logs cannot tell.

The procedure (docs/identification.md):

1. The logs are cut into segments (:mod:`._segments`); each segment's initial state is guessed
   from the measurements at its first row and their differences (the plant's
   ``identification.guess_state``).
2. Channel noise ``sigma_j``: as given (``noise``), with an encoder's quantization
   ``q^2 / 12`` added; else first from second differences,
   ``sigma^2 = mean((Delta^2 y)^2) / 6``, which white noise dominates at a log's rates.
3. The segment states alone are fitted (:data:`STATE_ITERATIONS` iterations, the parameters held:
   guesses from noisy differences are far from any flow, and would pull the parameters away
   first); then Levenberg–Marquardt (:mod:`._fit`) from the robot's values and ``starts - 1`` perturbed
   starts (positive parameters ``x exp(N(0, 0.3^2))``, the others ``+ N(0, (0.3 |v| + 3 deg)^2)``
   for an angle); the best is kept.
4. Each estimated ``sigma_j`` is replaced by the fit's residual RMS of its channel (corrected
   for the degrees of freedom, floored at ``q / sqrt(12)``), and the fit rerun, until no channel's
   noise changes by more than :data:`NOISE_TOLERANCE` (at most :data:`NOISE_PASSES` refits).
5. Identifiability: the parameters' information, with the segment states marginalized
   (a Schur complement) and scaled to unit diagonal, is eigendecomposed; an eigenvalue below
   :data:`IDENTIFIABILITY_TOLERANCE` of the largest is a direction the data do not see. The
   parameters with a component above 0.1 on it are named as not identifiable; one of them per
   such direction (the largest component) is held at the robot's value and the fit rerun, so
   that the others, and the combinations of the plant's ``identification.COMBINATIONS`` that the
   data do determine, get values and errors.
6. Uncertainty: ``Cov = s^2 (J^T J)^{-1}`` with ``s^2`` the weighted residual variance (data
   residuals over their degrees of freedom); 95 % intervals ``c +- 1.96 sigma_c`` in the fit's
   coordinates (so ``exp(.)`` of them for a positive parameter: always positive).
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import jax
import numpy as np

from hoopjax._pytree import cast_floats
from hoopjax.core import Timing
from hoopjax.identify._fit import LMResult, ShootingProblem, levenberg_marquardt
from hoopjax.identify._parameters import Parameter, resolve_parameters, with_coordinates
from hoopjax.identify._segments import Segments, cut
from hoopjax.identify.defaults import DEFAULT_MAX_DELAY, DEFAULT_SEGMENT, DEFAULT_STARTS

#: Relative eigenvalue of the scaled information below which a direction is not identifiable.
IDENTIFIABILITY_TOLERANCE = 1e-8
#: Half-width of a positive parameter's 95 % interval in log coordinates above which (an interval
#: spanning more than a factor 100) it is reported as not identifiable rather than estimated.
UNDETERMINED_HALF_WIDTH = math.log(10.0)
#: Component on an unseen direction above which a parameter is named as not identifiable.
CONFOUNDED_COMPONENT = 0.1
#: Refits at most with the noise re-estimated from the residuals, and the relative change of
#: every channel's noise below which they stop.
NOISE_PASSES = 4
NOISE_TOLERANCE = 0.02
#: Iterations of the fit of the segment states alone, before the parameters are freed.
STATE_ITERATIONS = 10
#: The 97.5 % normal quantile: 95 % intervals.
Z95 = 1.959963984540054


@dataclasses.dataclass(frozen=True)
class Estimate:
    """One parameter's result: ``value``, ``std_error`` and ``ci95`` in ``unit`` (None where
    not ``identifiable``), and ``start`` (the robot's value)."""

    name: str
    unit: str
    start: float
    value: float | None
    std_error: float | None
    ci95: tuple[float, float] | None
    identifiable: bool
    held: bool = False  #: held at ``start`` so that the others could be estimated

    def as_dict(self) -> dict:
        return {
            "value": self.value,
            "std_error": self.std_error,
            "ci95": None if self.ci95 is None else list(self.ci95),
            "identifiable": self.identifiable,
            "unit": self.unit,
            "start": self.start,
            **({"held_at_start": True} if self.held else {}),
        }


@dataclasses.dataclass(frozen=True)
class Identification:
    """What :func:`identify` found; ``system``: the closed loop with the fitted values (held ones
    at the robot's), ready to simulate; ``problem`` and ``z``: the fit, for its predictions."""

    estimates: tuple[Estimate, ...]
    correlation: np.ndarray
    confounded: tuple[dict, ...]
    combinations: tuple[dict, ...]
    channels: tuple[str, ...]
    noise: dict
    noise_source: dict
    residual_rms: dict
    cost: float
    scale: float
    degrees_of_freedom: int
    iterations: int
    starts: tuple[dict, ...]
    delay: int
    delay_costs: dict
    segment_rows: int
    wall_time_s: float
    system: Any
    problem: ShootingProblem
    z: np.ndarray

    def estimate(self, name: str) -> Estimate:
        return next(e for e in self.estimates if e.name == name)

    def predicted(self) -> np.ndarray:
        """The fit's prediction of every counted measurement, ``(S, K + 1, C)``."""
        return self.problem.predict(self.z)[0]


def log_channels(plant_package, logs, channels=None) -> tuple[str, ...]:
    """The measured channels a fit uses: those given (each in every log), else every channel of
    the plant that some log has."""
    known = tuple(plant_package.defaults.NOISE_CHANNELS)
    if channels is not None:
        channels = tuple(channels)
        if not channels:
            raise ValueError("--channels needs at least one channel")
        for c in channels:
            if c not in known:
                raise ValueError(f"--channels: unknown channel {c!r}; the plant's: {', '.join(known)}")
            for log in logs:
                if c not in log.columns:
                    raise ValueError(f"log {log.source!r} has no column {c!r}")
        return channels
    found = tuple(c for c in known if any(c in log.columns for log in logs))
    if not found:
        raise ValueError(f"the logs measure none of the plant's channels ({', '.join(known)})")
    return found


def _rows_per_segment(logs, seconds: float) -> tuple[int, float]:
    period = float(np.median(np.concatenate([np.diff(log.t) for log in logs])))
    if not (math.isfinite(seconds) and seconds > 0):
        raise ValueError(f"the segment length must be positive, got {seconds:g} s")
    rows = max(1, round(seconds / period))
    for log in logs:
        span = float(log.t[-1] - log.t[0])
        if span < rows * period * (1 - 1e-9) and len(log) - 1 < rows:
            raise ValueError(
                f"log {log.source!r} covers {span:g} s, shorter than one segment "
                f"({rows * period:g} s; give a shorter segment)"
            )
    return rows, period


def _noise_floor(plant_package, plant, channels, encoder_counts) -> np.ndarray:
    if encoder_counts is None:
        return np.zeros(len(channels))
    steps = plant_package.identification.quantization_steps(encoder_counts, plant)
    return np.array([steps.get(c, 0.0) / math.sqrt(12.0) for c in channels])


def _difference_noise(segments: Segments, logs, channels) -> np.ndarray:
    sigma = []
    for c in channels:
        d2 = np.concatenate(
            [np.diff(np.asarray(log.columns[c], float), 2) for log in logs if c in log.columns]
        )
        sigma.append(math.sqrt(float(np.mean(d2**2)) / 6.0) if d2.size else 0.0)
    return np.array(sigma)


def _guess_states(plant_package, plant, logs, channels, segments: Segments):
    import jax.numpy as jnp
    from jax.flatten_util import ravel_pytree

    guess = plant_package.identification.guess_state
    rates = {}
    for i, log in enumerate(logs):
        rates[i] = {
            c: np.gradient(np.asarray(log.columns[c], float), log.t) for c in channels if c in log.columns
        }
    states = []
    for s in range(segments.count):
        i, a = int(segments.log[s]), int(segments.first_row[s])
        values = {c: jnp.asarray(float(logs[i].columns[c][a])) for c in channels if c in logs[i].columns}
        rate = {c: jnp.asarray(float(r[a])) for c, r in rates[i].items()}
        states.append(guess(values, rate, plant))
    template = states[0]
    return template, np.stack([np.asarray(ravel_pytree(x)[0]) for x in states])


def _state_scale(template, channels, sigma, X0) -> np.ndarray:
    """Per component of the flat plant state: its channel's noise where it is measured, else 1 %
    of its spread over the segments' guesses."""
    fields = getattr(template, "_fields", ())
    scale = np.std(X0, axis=0) * 0.01 + 1e-6
    for k, name in enumerate(fields):
        if name in channels and k < scale.shape[0]:
            scale[k] = sigma[channels.index(name)]
    return np.maximum(scale, 1e-12)


def _starts(parameters: tuple[Parameter, ...], c0: np.ndarray, count: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    starts = [c0]
    for _ in range(count - 1):
        c = c0.copy()
        for i, p in enumerate(parameters):
            if p.positive:
                c[i] += rng.normal(0.0, 0.3)
            else:
                c[i] += rng.normal(0.0, 0.3 * abs(c0[i]) + (3.0 if p.unit == "deg" else 0.0))
        starts.append(c)
    return starts


def marginal_information(A: np.ndarray, n_p: int, free: np.ndarray) -> np.ndarray:
    """The free parameters' information with every segment state marginalized:
    ``A_pp - A_px A_xx^{-1} A_xp`` (a Schur complement)."""
    p = np.flatnonzero(free[:n_p])
    A_pp = A[np.ix_(p, p)]
    A_px = A[p, n_p:]
    A_xx = A[n_p:, n_p:]
    return A_pp - A_px @ np.linalg.solve(A_xx, A_px.T)


def unseen_directions(F: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(eigenvalues relative to the largest, the unseen unit directions as columns, the same in
    the fit's coordinates) of the information ``F`` scaled to unit diagonal."""
    d = np.sqrt(np.maximum(np.diag(F), 1e-300))
    C = F / np.outer(d, d)
    lam, V = np.linalg.eigh(C)
    relative = lam / max(float(lam[-1]), 1e-300)
    unseen = V[:, relative < IDENTIFIABILITY_TOLERANCE]
    return relative, unseen, unseen / d[:, None]


def identify(
    system,
    plant_package,
    logs,
    names,
    *,
    command: str = "tau",
    channels=None,
    segment: float = DEFAULT_SEGMENT,
    delay: int | str = 0,
    max_delay: int = DEFAULT_MAX_DELAY,
    noise: dict | None = None,
    encoder_counts: float | None = None,
    starts: int = DEFAULT_STARTS,
    seed: int = 0,
    max_step: float | None = None,
    on_progress=None,
) -> Identification:
    """Identify ``names`` (:func:`~hoopjax.identify.resolve_parameters`) of ``system`` (the robot
    as its file describes it: plant, actuator, friction) from ``logs``
    (:func:`hoopjax.logs.read_log`). ``delay``: rows by which the logged commands reach the
    robot late, or ``"auto"`` (each of 0..``max_delay`` fitted, the lowest cost kept);
    ``noise``: channel -> standard deviation (SI), the others estimated; ``max_step``: s, the
    longest RK4 step (default the plant's simulation step). Computes in float64."""
    t_start = time.perf_counter()
    if not jax.config.jax_enable_x64:
        raise ValueError('identification computes in float64: call jax.config.update("jax_enable_x64", True)')
    if not logs:
        raise ValueError("identification needs at least one log")
    if isinstance(starts, bool) or not isinstance(starts, int) or starts < 1:
        raise ValueError(f"starts must be a positive whole number, got {starts!r}")
    # Only the plant, actuator and friction act on a replayed log: one compiled program serves
    # every caller's loop whatever its timing and sensors.
    system = cast_floats(dataclasses.replace(system, timing=Timing(), sensors=None), "float64")
    parameters, system = resolve_parameters(plant_package, names, system)
    channels = log_channels(plant_package, logs, channels)
    noise = dict(noise or {})
    for c, value in noise.items():
        if c not in channels:
            raise ValueError(
                f"noise is given for {c!r}, which the fit does not use (channels: {', '.join(channels)})"
            )
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"the noise of {c} must be positive, got {value:g}")
    rows, _ = _rows_per_segment(logs, segment)
    step = float(plant_package.defaults.PAPER_DT if max_step is None else max_step)
    longest = max(float(np.max(np.diff(log.t))) for log in logs)
    substeps = max(1, math.ceil(longest / step - 1e-9))
    plant = system.plant
    floor = _noise_floor(plant_package, plant, channels, encoder_counts)
    c0 = np.array([p.coordinate(p.value_in(system)) for p in parameters], float)
    n_p = len(parameters)

    def problem_for(d: int) -> tuple[ShootingProblem, np.ndarray]:
        segments = cut(logs, channels, command, rows, d)
        template, X0 = _guess_states(plant_package, plant, logs, channels, segments)
        problem = ShootingProblem(system, parameters, channels, segments, substeps, template)
        return problem, X0

    given = np.array(
        [math.sqrt(noise[c] ** 2 + floor[j] ** 2) if c in noise else 0.0 for j, c in enumerate(channels)]
    )
    estimated = np.array([c not in noise for c in channels])

    def initial_sigma(problem):
        sigma = np.where(estimated, _difference_noise(problem.segments, logs, channels), given)
        scale = np.array(
            [np.std(np.concatenate([log.columns[c] for log in logs if c in log.columns])) for c in channels]
        )
        return np.maximum(sigma, np.maximum(floor, 1e-9 * (scale + 1e-9)))

    def fit(problem, X0, sigma, z0=None, held=(), all_starts=True):
        state_scale = _state_scale(problem.template, channels, sigma, X0)
        results = []
        if z0 is not None:
            candidates = [None]
        else:
            candidates = _starts(parameters, c0, starts, seed) if all_starts else [c0]
        for c in candidates:
            z = z0 if c is None else np.concatenate([c, X0.ravel()])
            if c is not None:  # the segment states first, from their guesses, with the parameters held
                z = levenberg_marquardt(problem, z, sigma, state_scale, range(n_p), STATE_ITERATIONS).z
            results.append(
                levenberg_marquardt(problem, z, sigma, state_scale, held, on_iteration=on_progress)
            )
        return results, state_scale

    delay_costs = {}
    if delay == "auto":
        if isinstance(max_delay, bool) or not isinstance(max_delay, int) or max_delay < 0:
            raise ValueError(f"max_delay must be a non-negative whole number, got {max_delay!r}")
        for d in range(max_delay + 1):
            problem, X0 = problem_for(d)
            results, _ = fit(problem, X0, initial_sigma(problem), all_starts=False)
            delay_costs[d] = results[0].cost
        delay = min(delay_costs, key=delay_costs.get)
    elif isinstance(delay, bool) or not isinstance(delay, int) or delay < 0:
        raise ValueError(f"delay must be a non-negative whole number of rows or 'auto', got {delay!r}")
    problem, X0 = problem_for(delay)
    sigma = initial_sigma(problem)
    results, state_scale = fit(problem, X0, sigma)
    best = min(results, key=lambda r: r.cost)
    start_log = tuple({"cost": r.cost, "iterations": r.iterations, "converged": r.converged} for r in results)
    # The noise from the residuals, and the fit again with it.
    weight = problem.segments.weight
    counted = weight.sum(axis=(0, 1))
    n_data = int(counted.sum())
    if n_data <= problem.size:
        raise ValueError(
            f"{n_data} measurements cannot determine {problem.size} unknowns "
            "(parameters and segment states): give longer logs or longer segments"
        )
    dof_fraction = 1.0 - problem.size / n_data
    iterations = sum(s["iterations"] for s in start_log)
    for _ in range(NOISE_PASSES):  # until the weights agree with the residuals they produce
        r, _ = problem.residuals(best.z, sigma, state_scale)
        rms_weighted = np.sqrt(np.sum(r**2, axis=(0, 1)) / np.maximum(counted * dof_fraction, 1.0))
        new = np.where(estimated, np.maximum(sigma * rms_weighted, np.maximum(floor, 1e-12)), sigma)
        settled = np.all(np.abs(new / sigma - 1.0) < NOISE_TOLERANCE)
        sigma = new
        (best,), state_scale = fit(problem, X0, sigma, z0=best.z)
        iterations += best.iterations
        if settled:
            break

    # Identifiability, and the fit with one parameter held per unseen direction.
    _, A, _, _ = problem.normal_equations(best.z, sigma, state_scale)
    free = np.ones(problem.size, bool)
    _, unseen, unseen_coordinates = unseen_directions(marginal_information(A, n_p, free))
    held: list[int] = []
    confounded = []
    flagged: set[int] = set()
    for k in range(unseen.shape[1]):
        v = unseen[:, k]
        members = [i for i in range(n_p) if abs(v[i]) > CONFOUNDED_COMPONENT]
        flagged.update(members)
        order = [i for i in np.argsort(-np.abs(v)) if i not in held]
        held.append(int(order[0]))
        confounded.append(
            {
                "parameters": [parameters[i].name for i in members],
                "direction": {parameters[i].name: float(v[i]) for i in members},
            }
        )
    z = best.z
    if held:
        z = z.copy()
        z[held] = c0[held]
        held_result: LMResult = levenberg_marquardt(problem, z, sigma, state_scale, held)
        z = held_result.z
        iterations += held_result.iterations
        best = held_result
        free[held] = False
    cost, A, _, r = problem.normal_equations(z, sigma, state_scale)
    if held:  # the unseen directions where the combinations are evaluated
        _, _, unseen_coordinates = unseen_directions(
            marginal_information(A, n_p, np.ones(problem.size, bool))
        )
    dof = n_data - int(free.sum())
    scale = float(np.sum(r**2)) / max(dof, 1)
    Af = A[np.ix_(free, free)]
    covariance_free = scale * np.linalg.inv(Af)
    covariance = np.zeros((problem.size, problem.size))
    covariance[np.ix_(free, free)] = covariance_free
    cov_p = covariance[:n_p, :n_p]

    estimates = []
    for i, p in enumerate(parameters):
        start = float(p.value(c0[i]))
        if i in flagged:
            estimates.append(Estimate(p.name, p.unit, start, None, None, None, False, held=i in held))
            continue
        c, sc = float(z[i]), math.sqrt(max(cov_p[i, i], 0.0))
        value = float(p.value(c))
        if p.positive and Z95 * sc > UNDETERMINED_HALF_WIDTH:  # its interval spans over 100x: no estimate
            estimates.append(Estimate(p.name, p.unit, start, None, None, None, False))
            continue
        if p.positive:
            estimates.append(
                Estimate(
                    p.name,
                    p.unit,
                    start,
                    value,
                    value * sc,
                    (math.exp(c - Z95 * sc), math.exp(c + Z95 * sc)),
                    True,
                )
            )
        else:
            estimates.append(Estimate(p.name, p.unit, start, value, sc, (c - Z95 * sc, c + Z95 * sc), True))
    d = np.sqrt(np.maximum(np.diag(cov_p), 1e-300))
    correlation = cov_p / np.outer(d, d)
    for i in flagged:
        correlation[i, :] = correlation[:, i] = np.nan
    fitted = with_coordinates(system, parameters, z[:n_p])
    combinations = (
        _combinations(plant_package, system, parameters, z[:n_p], cov_p, unseen_coordinates, flagged)
        if held
        else ()
    )
    residual_rms = {
        c: float(np.sqrt(np.sum((r[..., j] * sigma[j]) ** 2) / max(counted[j], 1)))
        for j, c in enumerate(channels)
    }
    return Identification(
        estimates=tuple(estimates),
        correlation=correlation,
        confounded=tuple(confounded),
        combinations=combinations,
        channels=channels,
        noise={c: float(sigma[j]) for j, c in enumerate(channels)},
        noise_source={c: ("given" if c in noise else "residuals") for c in channels},
        residual_rms=residual_rms,
        cost=float(cost),
        scale=scale,
        degrees_of_freedom=int(dof),
        iterations=int(iterations),
        starts=start_log,
        delay=int(delay),
        delay_costs={int(k): float(v) for k, v in delay_costs.items()},
        segment_rows=rows,
        wall_time_s=time.perf_counter() - t_start,
        system=fitted,
        problem=problem,
        z=z,
    )


def _combinations(plant_package, system, parameters, coordinates, cov_p, unseen, flagged) -> tuple[dict, ...]:
    """The plant's combinations that every unseen direction leaves unchanged and that involve a
    confounded parameter: their values and standard errors (delta method)."""
    values_of = plant_package.identification.values_of
    out = []
    for text, (function, unit) in plant_package.identification.COMBINATIONS.items():

        def combination(c, function=function):
            return function(values_of(with_coordinates(system, parameters, c).plant))

        gradient = np.asarray(jax.grad(combination)(np.asarray(coordinates)))
        if not any(abs(gradient[i]) > 0 for i in flagged):
            continue
        norm = float(np.linalg.norm(gradient)) * np.linalg.norm(unseen, axis=0)
        if np.any(np.abs(gradient @ unseen) > 1e-6 * norm) or not np.all(norm > 0):
            continue
        value = float(combination(np.asarray(coordinates)))
        out.append(
            {
                "combination": text,
                "value": value,
                "unit": unit,
                "std_error": math.sqrt(max(float(gradient @ cov_p @ gradient), 0.0)),
            }
        )
    return tuple(out)


def prediction_error(identification: Identification, plant_package, logs, system=None) -> dict:
    """Channel -> RMS error (SI) with which ``system`` (default: the fitted one) predicts
    ``logs`` segment by segment: the identification's segments, delay and noise, only each
    segment's initial state fitted (a log not used for the fit scores the model)."""
    system = identification.system if system is None else cast_floats(system, "float64")
    fit = identification.problem
    channels = log_channels(plant_package, logs, identification.channels)
    segments = cut(logs, channels, "tau", identification.segment_rows, identification.delay)
    template, X0 = _guess_states(plant_package, system.plant, logs, channels, segments)
    problem = ShootingProblem(system, fit.parameters, channels, segments, fit.substeps, template)
    c = np.array([p.coordinate(p.value_in(system)) for p in fit.parameters], float)
    sigma = np.array([identification.noise[ch] for ch in channels])
    state_scale = _state_scale(template, channels, sigma, X0)
    result = levenberg_marquardt(
        problem, np.concatenate([c, X0.ravel()]), sigma, state_scale, held=range(len(c))
    )
    r, _ = problem.residuals(result.z, sigma, state_scale)
    counted = segments.weight.sum(axis=(0, 1))
    return {
        ch: float(np.sqrt(np.sum((r[..., j] * sigma[j]) ** 2) / max(counted[j], 1)))
        for j, ch in enumerate(channels)
    }
