"""What a sweep asks of a distribution: the interface :class:`Box`, :class:`Grid` and a
user's own implement (an abstract base, as the core's components have)."""

from __future__ import annotations

import abc
from typing import Any, ClassVar


class AbstractDistribution(abc.ABC):
    """Rollout index -> sample, deterministically (hashable: part of the compiled program).

    Subclasses are frozen dataclasses with a ``nominal`` attribute (the controller's model, the
    box's centre) and implement :meth:`draw`; ``size`` is the number of distinct samples (a
    grid's), or None for a distribution that draws without end.
    """

    #: The number of distinct samples, or None (draw as many as asked).
    size: ClassVar[int | None] = None
    nominal: Any

    @abc.abstractmethod
    def draw(self, key, index, dtype) -> Any:
        """The :class:`~hoopjax.sweeps.Sample` of rollout ``index`` (pure; vmaps over indices)."""
