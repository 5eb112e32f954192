"""The command registry: every subcommand is a module with ``register(sub, helpers)``.

The built-in commands are listed here; other packages add theirs through the entry-point
group ``hoopjax.commands`` (the tuning package's ``tune`` and ``falsify``), with the same
``register`` signature and the same :class:`Helpers`, so that every command shares one set
of argument groups and checks and hoopjax never imports the tuning package.
"""

from __future__ import annotations

import importlib

from hoopjax.cli import _devices, _errors, _hardware, _outputs, _parse, _problem
from hoopjax.plants import DEFAULT_PLANT, defaults

#: name -> module, in the order ``hoopjax --help`` lists them.
COMMANDS = {
    "simulate": "hoopjax.cli._simulate",
    "plot": "hoopjax.cli._plot",
    "reproduce": "hoopjax.cli._reproduce",
    "animate": "hoopjax.cli._animate",
    "sweep": "hoopjax.cli._sweep",
    "bench": "hoopjax.cli._bench",
    "conditions": "hoopjax.cli._conditions",
    "export": "hoopjax.cli._export",
    "identify": "hoopjax.cli._identify",
    "excite": "hoopjax.cli._excite",
}
#: The entry-point group of commands from other packages.
PLUGIN_GROUP = "hoopjax.commands"


class Helpers:
    """The argument groups, parsers and checks a command module uses (built-in or plugin), for
    the plant ``model`` the command line names: ``defaults`` is its JAX-free defaults module,
    and the argument groups that depend on the plant take it already."""

    UsageError = _errors.UsageError
    warn = staticmethod(_errors.warn)
    GAINS_TEXT = _parse.GAINS_TEXT
    parse_floats = staticmethod(_parse.parse_floats)
    parse_gains = staticmethod(_parse.parse_gains)
    seed_value = staticmethod(_parse.seed_value)
    count_value = staticmethod(_parse.count_value)
    add_model_option = staticmethod(_problem.add_model_option)
    add_gains_option = staticmethod(_problem.add_gains_option)
    box_from = staticmethod(_problem.box_from)
    add_seed_option = staticmethod(_problem.add_seed_option)
    add_progress_option = staticmethod(_problem.add_progress_option)
    resolve_hardware = staticmethod(_hardware.resolve_hardware)
    nominal = staticmethod(_problem.nominal_model)
    plant_package = staticmethod(_problem.plant_package)
    add_device_options = staticmethod(_devices.add_device_options)
    configure_devices = staticmethod(_devices.configure_devices)
    output_dir = staticmethod(_outputs.output_dir)
    atomic_write = staticmethod(_outputs.atomic_write)

    def __init__(self, model: str = DEFAULT_PLANT):
        self.model = model
        self.defaults = defaults(model)

    def add_controller_option(self, p) -> None:
        _problem.add_controller_option(p, self.defaults)

    def add_actuator_option(self, p) -> None:
        _problem.add_actuator_option(p, self.defaults)

    def add_box_from_options(self, p) -> None:
        _problem.add_box_from_options(p, self.defaults)

    def add_hardware_options(self, p, timing: bool = True) -> None:
        _hardware.add_hardware_options(p, self.defaults, timing)


def register_commands(sub, model: str = DEFAULT_PLANT) -> None:
    """Add every built-in and plugin subcommand to ``sub`` (argparse subparsers), their flags and
    defaults those of plant ``model``."""
    from importlib.metadata import entry_points

    helpers = Helpers(model)
    for module in COMMANDS.values():
        importlib.import_module(module).register(sub, helpers)
    for ep in entry_points(group=PLUGIN_GROUP):
        ep.load()(sub, helpers)
