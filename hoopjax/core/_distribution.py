"""What a sweep asks of a distribution: the interface every plant's boxes and grids implement
(an abstract base, as the core's components have).

A distribution maps a rollout's global index to its sample, deterministically and purely (so a
rollout's sample does not depend on chunking, device or process count), and turns a sample into
the :class:`Case` the loop runs: the true plant with its environment, and the initial state. The
sweep engine (:mod:`hoopjax.sweeps`) and the tuner call only these methods; each plant's folder
defines its own distributions (the hoop's: :mod:`hoopjax.plants.hoop.distributions`).
"""

from __future__ import annotations

import abc
import math
from typing import Any, ClassVar, NamedTuple

from hoopjax.core._references import fixed_point


def check_range(name: str, bounds, *, positive: bool = False) -> tuple[float, float]:
    """``(low, high)`` of a distribution's range as floats: ValueError unless both are finite with
    ``low <= high`` (and, for factors, ``low > 0``)."""
    lo, hi = (float(b) for b in bounds)
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        raise ValueError(f"{name}: a range needs finite low <= high, got ({lo:g}, {hi:g})")
    if positive and lo <= 0:
        raise ValueError(f"{name}: factors must be positive, got ({lo:g}, {hi:g})")
    return lo, hi


class Case(NamedTuple):
    """One rollout's true plant (an :class:`~hoopjax.core.AbstractPlant`, environment included)
    and the user's initial state (batched under vmap)."""

    plant: Any
    x0: Any


class AbstractDistribution(abc.ABC):
    """Rollout index -> sample, deterministically (hashable: part of the compiled program).

    Subclasses are frozen dataclasses with a ``nominal`` attribute (the controller's model, the
    box's centre); ``size`` is the number of distinct samples (a grid's), or None for a
    distribution that draws without end; ``model`` names the registered plant whose defaults
    (horizon, step) a sweep of it takes.
    """

    #: The number of distinct samples, or None (draw as many as asked).
    size: ClassVar[int | None] = None
    #: The registered plant (:mod:`hoopjax.plants`) the samples are of ("" for none).
    model: ClassVar[str] = ""
    nominal: Any

    @abc.abstractmethod
    def draw(self, key, index, dtype) -> Any:
        """The sample of rollout ``index`` (a pytree; pure, vmaps over indices)."""

    @abc.abstractmethod
    def case(self, sample) -> Case:
        """The true plant and initial state that ``sample`` stands for."""

    @abc.abstractmethod
    def nominal_case(self) -> Case:
        """A concrete case of the nominal model, checked before a sweep compiles."""

    @abc.abstractmethod
    def columns(self, sample) -> dict:
        """``name -> values``: the sample as results record it (one array per name, SI units;
        works on a batch of samples as numpy arrays)."""

    @abc.abstractmethod
    def nominal_controller(self, gains=None) -> Any:
        """The controller a sweep runs when given none: ``gains`` (None: the default ones) on the
        nominal model."""

    def reference(self) -> Any:
        """The reference a sweep follows when given none (default: the set point 1 m of a plant
        with a scalar output; a plant with another output's distribution overrides it)."""
        return fixed_point()


class AbstractBox(AbstractDistribution):
    """A distribution that is the image of the uniform unit cube: ``draw`` is distributed as
    :meth:`at` of a point uniform in ``[0, 1]^dimension``.

    What searches and rare-event estimators over the box ask of it (falsification,
    :func:`hoopjax.sweeps.failure_probability`): they choose the cube points, and a sweep runs
    ``at(point)`` for each (``hoopjax.sweeps.sweep(box, points=...)``).
    """

    @property
    @abc.abstractmethod
    def coordinates(self) -> tuple:
        """The cube's coordinates in order: ``(name, (low, high))`` each, the range that 0 and 1 map
        to (in the units of the sample's own field; a factor of a nominal value for a scaled
        parameter)."""

    @property
    def dimension(self) -> int:
        """The number of cube coordinates."""
        return len(self.coordinates)

    @property
    def has_volume(self) -> bool:
        """Whether any coordinate has a range of positive width (else every draw is the same)."""
        return any(high > low for _, (low, high) in self.coordinates)

    @abc.abstractmethod
    def at(self, z, dtype) -> Any:
        """The sample at cube point ``z`` (shape ``(dimension,)``; 0 is each range's low end, 1 its
        high end). Pure and differentiable in ``z``; vmaps over points."""

    @property
    def varies_initial_state(self) -> bool:
        """Whether the box draws initial states too (default: no; every point starts alike).
        Falsification reports plants and inclines, so it refuses a box that does."""
        return False

    @abc.abstractmethod
    def report(self, sample) -> dict:
        """A concrete sample as a falsification report gives it, to be rerun from the command
        line: ``{"plant": {parameter: value}, "<angle>_deg": value, ...}`` with one entry per
        incline angle of the plant (``defaults.INCLINE_DEG``), SI units and degrees."""
