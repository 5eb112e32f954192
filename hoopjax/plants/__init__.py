"""The plant registry: one folder per robot, named here by one line each (gymnax's registry).

A robot's folder ``hoopjax/plants/NAME/`` holds everything specific to it and imports
the core. Its package exports ``NAME`` (its registry name), ``PLANT`` (a subclass of
:class:`hoopjax.core.AbstractPlant`) and these modules:

- ``defaults``: every default, without JAX (the command line's ``--help`` reads it, for every
  command, so each name is required): the names a robot file's tables take,
  ``PARAMETER_UNITS`` (its [plant]), ``ACTUATORS``, ``NOISE_CHANNELS`` (its [noise]) and
  ``FRICTION_FIELDS`` (its [friction]); ``SCENARIOS``, ``CONTROLLERS``, ``INCLINE_DEG`` and
  ``INCLINE_HELP``, ``SCALED_FIELDS``, the sweep's ``SWEEP_T``, ``SWEEP_DT``, ``SWEEP_SPREAD``,
  ``SWEEP_BETA_DEG``, ``SWEEP_INCLINE`` (its incline, with ``B`` the bound) and ``BOX_FIELDS``
  (what its box scales), and ``TUNE_INIT`` (the gains a tuning run starts from);
- ``nominal_model(actuator, overrides)``: the controller's model a robot file describes (its
  parameters name their ``actuator`` preset and give ``as_dict()``),
  ``Friction`` (built from a robot file's [friction]) and ``Noise`` (its sensor noise, one
  standard deviation per channel of ``defaults.NOISE_CHANNELS``, from a robot file's [noise]);
- ``controllers``: ``controller(name, nominal, gains)``, each of ``defaults.CONTROLLERS`` (what
  ``--controller`` builds);
- ``distributions``: its sweeps' distributions (:class:`hoopjax.core.AbstractDistribution`),
  ``box()`` the default one (its ``nominal_case`` and ``nominal_controller`` are what a robot
  file's hardware is checked with);
- ``examples``: its components for the conformance suite (``tests/test_conformance.py``);
- ``scenarios`` (``SCENARIOS``, ``paper_scenario``, ``to_npz_dict``, ``reference_of``), ``plots``
  (``draw``, ``draw_tracking``), ``animation`` and ``reproduce``: what ``simulate``, ``plot``,
  ``animate`` and ``reproduce`` call for the plant that ``--model NAME`` (or a robot file's
  ``model``) names;
- for ``tune`` and ``falsify``: ``conditions.default_constants`` (the constants of the gain
  conditions the tuned PID stays inside), ``distributions.scenario_box`` (the box a scenario's
  rollouts start from) with its :meth:`~hoopjax.core.AbstractBox.report`, and
  ``defaults.TUNE_INIT`` (the gains a run starts from);
- optional, for the commands that need them (a plant without them refuses ``identify`` and
  ``excite``, or ``export``, in one line): ``identification`` (what ``identify`` fits) and
  ``export``: ``interface(controller)`` (a :class:`hoopjax.core.ControllerInterface`: the C
  names and units) and ``controller_from_report`` (a tuning result's controller), for ``export``.

The core imports nothing of any folder (tested); the sweep engine, the robot file and the command
line reach a plant only through these names (the command line's flags and defaults are those of
the plant it names), and so does the tuner (``tuning.problem.TuningProblem(..., model=NAME)``).
"""

from __future__ import annotations

import importlib

#: name -> the package of its folder.
REGISTRY = {
    "hoop": "hoopjax.plants.hoop",
    "sphere": "hoopjax.plants.sphere",
}

#: The plant every command uses.
DEFAULT_PLANT = "hoop"


def names() -> tuple[str, ...]:
    """The registered plants' names."""
    return tuple(REGISTRY)


def load(name: str):
    """The package of plant ``name`` (ValueError naming the known ones otherwise)."""
    if name not in REGISTRY:
        raise ValueError(f"unknown model {name!r}; known: {', '.join(REGISTRY)}")
    return importlib.import_module(REGISTRY[name])


def defaults(name: str):
    """The JAX-free defaults module of plant ``name`` (ValueError naming the known ones otherwise)."""
    if name not in REGISTRY:
        raise ValueError(f"unknown model {name!r}; known: {', '.join(REGISTRY)}")
    return importlib.import_module(f"{REGISTRY[name]}.defaults")


def provides(name: str, module: str) -> bool:
    """Whether plant ``name``'s folder has the optional ``module`` (``identification``, ``export``)."""
    import importlib.util

    load(name)
    return importlib.util.find_spec(f"{REGISTRY[name]}.{module}") is not None
