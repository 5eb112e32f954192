"""Actuators: what turns the controller's torque command into torque on the joint.

:class:`TorqueSource` is the paper's ideal actuator (optionally torque-limited; it lives in
the core, whose default actuator it is);
:class:`DCMotor` a brushed DC gear motor with driver, voltage and current
limits and reflected rotor inertia. Both implement the interface documented in
``hoopjax/core/_actuator.py`` (``limit``, ``init``, ``drive``,
``reflected_inertia``, ``validate``); a new actuator is a new module implementing it.
"""

from hoopjax.actuators._dc_motor import MOTOR_FIELDS, DCMotor
from hoopjax.core import AbstractActuator, Drive, TorqueSource
from hoopjax.core._saturation import limit_torque, saturate

__all__ = ["MOTOR_FIELDS", "AbstractActuator", "DCMotor", "Drive", "TorqueSource", "limit_torque", "saturate"]
