r"""A brushed DC gear motor behind a torque-mode driver.

Motor shaft speed ``omega_m = N w`` (``w`` the joint speed; for the hoop ``omega - omega_a``),
armature current ``I``, terminal voltage ``V``:

.. math::

    L\,\dot I = V - R I - k_e\,\omega_m, \qquad \tau = \eta^{s} N k_t I,
    \quad s = \tanh(k_t \omega_m I / P_s)

(``L = 0``: quasi-static, ``I = (V - k_e \omega_m)/R``). The gearbox passes a
fraction ``eta`` of the power in the direction it flows: driving (``s = 1``)
the joint gets ``eta`` of the motor's torque, back-driven (``s = -1``) the
joint must supply ``1/eta`` of it; ``P_s`` (1 W by default) smooths the switch. The rotor adds
``N^2 J_m`` to the joint inertia (:func:`hoopjax.plants.hoop.dynamics.loaded_accelerations`).

The driver turns the torque command ``tau_c`` into a voltage with back-EMF
feed-forward, ``V = R\,\tau_c/(\eta^{s_c} N k_t) + k_e \omega_m`` with
``s_c = tanh(tau_c w / P_s)`` the direction it expects, limits it so that
the quasi-static current stays within ``+-I_max``
(``V \in [k_e\omega_m - R I_{max},\ k_e\omega_m + R I_{max}]``) and then to the
supply, ``|V| <= V_max``. Unsaturated, with ``L = 0``, the motor delivers the
command (exactly where ``|tau_c w| >> P_s``; within a watt of zero power the
two direction switches blend); saturated, it follows the motor's torque-speed line
``tau = eta N k_t (V_max - k_e N w) / R``. The driver acts continuously
(a current loop far faster than the control rate), so a held command still
sees the instantaneous back-EMF.

Power: ``V I = R I^2 + d/dt(L I^2 / 2) + k_e omega_m I``; with ``k_e = k_t``
(SI units) the last term is the electromagnetic power, and the gearbox loss
``k_t omega_m I - tau w`` is never negative (both tested against the rate of
change of the Lagrangian energy).
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

from hoopjax._pytree import is_concrete, pytree_dataclass, static_field
from hoopjax._validate import require_positive
from hoopjax.core import AbstractActuator, Drive
from hoopjax.core._saturation import MAX_PARAMETER, limit_torque, require_limit, saturate

#: The parameters of a motor file, in SI units, with their meaning.
MOTOR_FIELDS = {
    "resistance": "armature resistance R (ohm)",
    "inductance": "armature inductance L (H); 0: quasi-static current",
    "torque_constant": "k_t (N m / A)",
    "back_emf_constant": "k_e (V s / rad)",
    "gear_ratio": "N (motor turns per joint turn)",
    "efficiency": "gearbox efficiency eta, in (0, 1]",
    "voltage_limit": "supply voltage V_max (V)",
    "current_limit": "driver current limit I_max (A)",
    "rotor_inertia": "rotor inertia J_m at the motor shaft (kg m^2)",
}


@pytree_dataclass
class DCMotor(AbstractActuator):
    """Brushed DC gear motor and driver (SI units; every numeric field a pytree leaf).

    The defaults are representative of a 150 W, 24 V brushed DC motor with a
    43:1 planetary gearhead, the class of drive a 4-kg hoop robot needs
    (docs/realism.md): current limited by the driver to 10 A, so 9.35 N m at the
    joint while driving (13.0 N m at standstill, where no power flows through the
    gearbox), and a no-load joint speed of 18.5 rad/s.
    ``inductive`` (static) selects the current as a state (``L > 0``); the
    quasi-static model (``L = 0``) is the default, since the electrical time
    constant L/R (0.27 ms here) is far below any control period.
    """

    resistance: float = 0.299
    inductance: float = 0.0
    torque_constant: float = 0.0302
    back_emf_constant: float = 0.0302
    gear_ratio: float = 43.0
    efficiency: float = 0.72
    voltage_limit: float = 24.0
    current_limit: float = 10.0
    rotor_inertia: float = 1.42e-5
    efficiency_smoothing: float = 1.0  #: W, the power scale P_s of the gearbox's direction switch
    tau_max: float | None = None  #: optional limit on the torque command (N m)
    smooth: bool = static_field(default=False)  #: smooth saturation of the voltage and command limits
    inductive: bool = static_field(default=False)

    @classmethod
    def from_dict(cls, values: dict, **static) -> DCMotor:
        """A motor from the fields of :data:`MOTOR_FIELDS` (the motor file's keys)."""
        unknown = sorted(set(values) - set(MOTOR_FIELDS))
        if unknown:
            raise ValueError(f"motor: unknown parameter {unknown[0]!r}; known: {', '.join(MOTOR_FIELDS)}")
        motor = cls(**{k: float(v) for k, v in values.items()}, **static)
        return dataclasses.replace(motor, inductive=bool(motor.inductance > 0))

    def limit(self, command):
        return limit_torque(command, self.tau_max, self.smooth)

    def without_limit(self):
        return dataclasses.replace(self, tau_max=None)

    def init(self, dtype, shape: tuple = ()):
        """The motors' currents (A, one per motor) when inductive; none otherwise."""
        return jnp.zeros(shape, dtype) if self.inductive else ()

    def drive(self, state, command, w) -> Drive:
        back_emf = self.back_emf_constant * self.gear_ratio * w
        motor_torque_per_amp = self.gear_ratio * self.torque_constant
        # The driver asks for the current that gives the command through the gearbox in the
        # direction the power would flow (less current when the joint back-drives the motor).
        expected_flow = jnp.tanh(command * w / self.efficiency_smoothing)
        wanted = (
            self.resistance * command / (self.efficiency**expected_flow * motor_torque_per_amp) + back_emf
        )
        window = self.resistance * self.current_limit
        voltage = saturate(wanted, back_emf - window, back_emf + window, self.smooth)
        voltage = saturate(voltage, -self.voltage_limit, self.voltage_limit, self.smooth)
        if self.inductive:
            current = state
            state_dot = (voltage - self.resistance * current - back_emf) / self.inductance
        else:
            current = (voltage - back_emf) / self.resistance
            state_dot = ()
        flow = jnp.tanh(motor_torque_per_amp * current * w / self.efficiency_smoothing)
        tau = self.efficiency**flow * motor_torque_per_amp * current
        return Drive(tau=tau, state_dot=state_dot, power_in=voltage * current, current=current)

    def reflected_inertia(self):
        return self.gear_ratio**2 * self.rotor_inertia

    def electrical_time_constant(self) -> float:
        return float(np.max(np.asarray(self.inductance) / np.asarray(self.resistance)))

    def validate_step(self, dt: float) -> None:
        """RK4 is stable on the current's equation only for dt <= 2.5 L/R."""
        if not self.inductive:
            return
        tau_e = self.electrical_time_constant()
        if float(dt) > 2.5 * tau_e:
            raise ValueError(
                f"the motor's electrical time constant L/R = {tau_e:.3g} s needs dt <= {2.5 * tau_e:.3g} s "
                f"for RK4 to be stable (got dt = {float(dt):g} s); use the quasi-static motor (inductance 0)"
            )

    def validate(self, name: str = "motor") -> None:
        if not is_concrete(self):
            return
        for field in ("resistance", "torque_constant", "back_emf_constant", "gear_ratio", "efficiency",
                      "voltage_limit", "current_limit", "rotor_inertia", "efficiency_smoothing"):  # fmt: skip
            value = require_positive(f"{name}: {field}", getattr(self, field))
            if np.any(value > MAX_PARAMETER):
                raise ValueError(f"{name}: {field} = {value.max():g} is too large to compute with")
        if np.any(np.asarray(self.efficiency) > 1):
            raise ValueError(f"{name}: efficiency must be in (0, 1], got {float(np.max(self.efficiency)):g}")
        inductance = np.asarray(self.inductance, dtype=float)
        if not np.all(np.isfinite(inductance)) or np.any(inductance < 0):
            raise ValueError(f"{name}: inductance must be finite and non-negative, got {inductance.min():g}")
        if self.inductive and np.any(inductance == 0):
            raise ValueError(
                f"{name}: an inductive motor needs inductance > 0 (use inductive=False for L = 0)"
            )
        if self.tau_max is not None:
            require_limit(f"{name}: torque limit", self.tau_max)
