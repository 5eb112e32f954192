"""The hoop's defaults, in one place and without JAX (the command line reads them for ``--help``).

The paper's scenario (Madhushani, Maithripala and Berg, Section V): gains (16, 7, 4),
incline 20 deg, the true plant's masses and inertias 1.5 x nominal, initial state
(-2, -0.1, 0, 0.1, 0), 30 s; and the project's sweep settings.
"""

from __future__ import annotations

#: k_p, k_d, k_I of eq. (PIDcontroller), the paper's (one source: hoopjax._paper).
from hoopjax._paper import PAPER_GAINS as PAPER_GAINS

#: The registry name of this plant (hoopjax.plants.REGISTRY).
NAME = "hoop"

#: deg, the paper's incline.
PAPER_BETA_DEG = 20.0
#: The paper's "50 % different" plant: masses and inertias x 1.5 (r, l, g exact).
PAPER_PLANT_SCALE = 1.5
#: The initial state's components (``simulate --x0``): State's fields.
INITIAL_STATE = ("o", "omega", "theta_a", "omega_a", "o_int")
#: (o, omega, theta_a, omega_a, o_int) at t = 0, the paper's.
PAPER_INITIAL_STATE = (-2.0, -0.1, 0.0, 0.1, 0.0)
#: s, the paper's horizon, and the step of simulate and reproduce.
PAPER_T = 30.0
PAPER_DT = 1e-3
#: deg: a scenario's incline, the paper's (the command line's ``--beta-deg``).
INCLINE_DEG = {"beta": PAPER_BETA_DEG}
#: The incline flag's help.
INCLINE_HELP = {"beta": "incline angle"}
#: A scenario's true plant, its horizon and step: the paper's.
SCENARIO_PLANT_SCALE = PAPER_PLANT_SCALE
SCENARIO_T = PAPER_T
SCENARIO_DT = PAPER_DT
#: The paper's three references (the keys of hoopjax.core.SCENARIO_REFERENCES, equal by test).
SCENARIOS = ("fixed_point", "linear_velocity", "sinusoidal")
#: The controllers a scenario, sweep or tune can run (the first is the default).
CONTROLLERS = ("pid", "lqi")
#: The actuator presets.
ACTUATORS = ("pendulum", "cart")
#: A sweep's horizon (s) and RK4 step (s): success agrees with dt = 1 ms on 99.9 % of box
#: rollouts (docs/sweeps.md).
SWEEP_T = 40.0
SWEEP_DT = 0.0025
#: The sweep's box: m_h, I_h, m_a, I_a x U[1 - s, 1 + s], beta ~ U[-B, B] deg.
SWEEP_SPREAD = 0.5
SWEEP_BETA_DEG = 20.0
#: The sweep's incline, as ``--beta-deg`` B draws it.
SWEEP_INCLINE = "beta ~ U[-B, B] degrees"
#: Standard errors on either side of an identified value that a box from an identification spans.
BOX_STANDARD_ERRORS = 3.0

#: The masses and inertias a model error scales (r, l and g exact; PlantParams.scaled).
SCALED_FIELDS = ("m_h", "I_h", "m_a", "I_a")
#: What the sweep's box scales: the same.
BOX_FIELDS = SCALED_FIELDS
#: SI units of the plant parameters (robot files, summaries, exported C).
PARAMETER_UNITS = {
    "m_h": "kg",
    "I_h": "kg m^2",
    "r": "m",
    "m_a": "kg",
    "I_a": "kg m^2",
    "l": "m",
    "g": "m/s^2",
}
#: The measured channels (a log's columns, a robot file's [noise]), with their SI units.
CHANNEL_UNITS = {"o": "m", "omega": "rad/s", "theta_a": "rad", "omega_a": "rad/s"}
#: A command log's command column (N m), for ``simulate --commands`` and ``identify``.
COMMAND_COLUMNS = ("tau",)
#: Magnitudes beyond which a log's column is refused (SI units, with the command tau): a kilometre,
#: a thousand turns, a hundred turns a second, 10 kN m; nothing a hoop robot logs.
LOG_LIMITS = {"o": 1e3, "omega": 600.0, "theta_a": 6e3, "omega_a": 600.0, "tau": 1e4}
#: The sensor channels a robot file's [noise] names (hoopjax.plants.hoop.Noise, equal by test).
NOISE_CHANNELS = tuple(CHANNEL_UNITS)
#: The fields of a robot file's [friction] (hoopjax.plants.hoop.Friction, equal by test).
FRICTION_FIELDS = ("viscous", "coulomb", "rolling", "smoothing_speed")
#: The PID gains' units: the linearized loop is s^3 + k_d s^2 + r k_p s + r k_I = 0 (docs/model.md).
GAIN_UNITS = {"kp": "1/(m s^2)", "kd": "1/s", "ki": "1/(m s^3)"}
#: The PID's gains a tuning run starts from (inside the conditions with room on every side).
TUNE_INIT = (4.0, 2.0, 0.5)
#: The units of the LQI's gains K on (o_e, omega_e, theta_a, omega_a, xi).
LQI_GAIN_UNITS = ("N m/m", "N m s/rad", "N m/rad", "N m s/rad", "N m/(m s)")
