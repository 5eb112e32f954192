"""Actuators: what turns the controller's torque command into torque on the joint.

:class:`TorqueSource` is the paper's ideal actuator (optionally torque-limited);
:class:`DCMotor` a brushed DC gear motor with driver, voltage and current
limits and reflected rotor inertia. Both implement the interface documented in
``hoopjax/actuators/_interface.py`` (``limit``, ``init``, ``drive``,
``reflected_inertia``, ``validate``); a new actuator is a new module implementing it.
"""

from hoopjax.actuators._dc_motor import MOTOR_FIELDS, DCMotor
from hoopjax.actuators._interface import Drive
from hoopjax.actuators._saturation import limit_torque, saturate
from hoopjax.actuators._torque_source import TorqueSource

__all__ = ["MOTOR_FIELDS", "DCMotor", "Drive", "TorqueSource", "limit_torque", "saturate"]
