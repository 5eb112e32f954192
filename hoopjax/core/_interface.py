"""The names and units of a controller's inputs and parameters, as a plant states them.

A plant folder's ``export`` module gives one :class:`ControllerInterface` per controller;
:mod:`hoopjax.export` names the C arrays, macros and their unit comments after it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping


@dataclasses.dataclass(frozen=True)
class Signal:
    """One named scalar of the C interface: its name, unit and meaning."""

    name: str
    unit: str
    meaning: str


@dataclasses.dataclass(frozen=True)
class ControllerInterface:
    """What a plant tells the C exporter (:mod:`hoopjax.export`) about a controller's inputs.

    ``prefix``: of every C name (``hoop_controller``); ``measurement``: the plant state's
    leaves in order, as the controller reads them; ``reference``: the reference's
    position, velocity and acceleration leaves; ``parameters``: leaf path (``gains.kp``,
    ``nominal.m_h``) -> (unit, meaning) of the controller's parameters; ``title``: one line
    naming the controller for the header comment.
    """

    prefix: str
    measurement: tuple[Signal, ...]
    reference: tuple[Signal, ...]
    parameters: Mapping[str, tuple[str, str]]
    title: str
