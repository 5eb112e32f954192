"""The sphere's defaults, in one place and without JAX (the command line reads them for ``--help``).

Its scenarios run the nominal sphere (as the true plant and as the controller's model) with the
paper's gains (16, 7, 4) on a 10 deg incline rising along psi = 30 deg, for 60 s at dt = 2.5 ms
(docs/sphere.md); its sweeps' box draws the masses and inertias x U[0.5, 1.5], the slope in
U[0, 10] deg and its direction in U[0, 360) deg.
"""

from __future__ import annotations

#: k_p, k_d, k_I of the geometric PID, the paper's (one source: hoopjax._paper).
from hoopjax._paper import PAPER_GAINS as PAPER_GAINS

#: The registry name of this plant (hoopjax.plants.REGISTRY).
NAME = "sphere"

#: The scenarios (hoopjax.plants.sphere.scenarios; the first is the default).
SCENARIOS = ("go_to_point", "straight_line", "circle")
#: The controllers a scenario or sweep can run (the first is the default).
CONTROLLERS = ("pid", "lqi")
#: The actuator presets: the pendulum on its spherical joint.
ACTUATORS = ("pendulum",)
#: deg: a scenario's incline (its slope, and the direction in the plane along which it rises).
INCLINE_DEG = {"beta": 10.0, "psi": 30.0}
#: The initial state's components (``simulate --x0``): the centre's position (m), the shell's and
#: the pendulum's attitude quaternions (scalar first; each must stay a unit quaternion) and their
#: angular velocities (rad/s, plane frame).
INITIAL_STATE = (
    "x", "y", "q_s_0", "q_s_1", "q_s_2", "q_s_3", "q_a_0", "q_a_1", "q_a_2", "q_a_3",
    "omega_s_1", "omega_s_2", "omega_s_3", "omega_a_1", "omega_a_2", "omega_a_3",
)  # fmt: skip
#: m: where the robot starts to go to the origin (``go_to_point``, the sweeps' box).
START_POSITION = (-3.0, 0.0)
#: The incline flags' help: what each angle of ``INCLINE_DEG`` is.
INCLINE_HELP = {"beta": "slope of the incline", "psi": "direction in the plane along which the incline rises"}
#: A scenario's true plant: the nominal sphere (masses and inertias x 1).
SCENARIO_PLANT_SCALE = 1.0
#: s: a scenario's horizon and RK4 step.
SCENARIO_T = 60.0
SCENARIO_DT = 2.5e-3
#: A sweep's horizon (s) and step (s).
SWEEP_T = 60.0
SWEEP_DT = 2.5e-3
#: The sweep's box: BOX_FIELDS x U[1 - s, 1 + s], beta ~ U[0, B] deg along psi ~ U[0, 360) deg (a
#: slope of -beta along psi is +beta along psi + 180 deg).
SWEEP_SPREAD = 0.5
SWEEP_BETA_DEG = 10.0
#: The sweep's incline, as ``--beta-deg`` B draws it.
SWEEP_INCLINE = "beta ~ U[0, B] degrees, rising along psi ~ U[0, 360) degrees"

#: SI units of the plant parameters (robot files, summaries), in SphereParams' order.
PARAMETER_UNITS = {
    "m_s": "kg",
    "I_s": "kg m^2",
    "r": "m",
    "m_a": "kg",
    "J_1": "kg m^2",
    "J_2": "kg m^2",
    "J_3": "kg m^2",
    "l": "m",
    "g": "m/s^2",
}
#: The masses and inertias a model error scales (r, l and g stay exact, as for the hoop).
SCALED_FIELDS = ("m_s", "I_s", "m_a", "J_1", "J_2", "J_3")
#: The pendulum's second moments about its centre of mass along its body axes, ``S_i = int x_i^2 dm``
#: (kg m^2): ``J_1 = S_2 + S_3``, ``J_2 = S_1 + S_3``, ``J_3 = S_1 + S_2``. Any non-negative moments
#: make a body; three principal inertias scaled independently need not (the triangle inequality).
MOMENT_FIELDS = ("S_1", "S_2", "S_3")
#: What the sweep's box scales: the masses, the shell's inertia and the pendulum's second moments
#: (scaling J_1, J_2, J_3 independently by U[0.5, 1.5] made 21 % of the draws impossible bodies).
BOX_FIELDS = ("m_s", "I_s", "m_a", *MOMENT_FIELDS)
#: The measured channels' noise a robot file's [noise] takes (hoopjax.plants.sphere.Noise), with
#: their SI units: the centre's position (odometry), the pendulum's attitude (an IMU's, as a
#: rotation vector) and the two angular velocities (gyros).
CHANNEL_UNITS = {"p": "m", "attitude": "rad", "omega_s": "rad/s", "omega_a": "rad/s"}
NOISE_CHANNELS = tuple(CHANNEL_UNITS)
#: The fields of a robot file's [friction] (hoopjax.core.Friction).
FRICTION_FIELDS = ("viscous", "coulomb", "rolling", "smoothing_speed")
#: A command log's columns after t (N m, plane frame), for ``simulate --commands``.
COMMAND_COLUMNS = ("tau_1", "tau_2", "tau_3")
#: Magnitudes beyond which a command log's value is refused (N m).
LOG_LIMITS = {"tau_1": 1e4, "tau_2": 1e4, "tau_3": 1e4}
#: The PID gains' units (as the hoop's: the same error dynamics along each direction).
GAIN_UNITS = {"kp": "1/(m s^2)", "kd": "1/s", "ki": "1/(m s^3)"}
#: The PID's gains a tuning run starts from: the paper's, which satisfy the sphere's conditions
#: (the hoop's start (4, 2, 0.5) does not: k_I above its bound 0.22).
TUNE_INIT = tuple(float(k) for k in PAPER_GAINS)
