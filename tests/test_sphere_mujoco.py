"""The sphere against an independent engine: MuJoCo (the ``mujoco`` test extra; skipped without it).

The sphere is rebuilt in MuJoCo from its description alone: a free-jointed shell (a sphere geom with
explicit inertia) and a pendulum on a ball joint at its centre, on a flat plane whose incline is a
tilted gravity. Rolling without slipping is a stiff, high-friction contact (condim 3: no torsional
friction, so the spin about the normal stays free) whose friction rows MuJoCo's no-slip solver
makes hard. Both engines integrate RK4 in float64 from the same full 3-D state (rolling, spinning,
swinging), without torque, for 3 s at dt = 2.5e-5; the shell centre's path and both attitudes are
compared. Measured (MuJoCo 4.2): 1.4e-10 m on a 10 deg incline rising along 30 deg; the error is
the contact's compliance (exactly 1/stiffness: 1.4e-8 m at k = 1e6, 1.4e-9 at 1e7), not either
integrator (hoopjax against itself at dt/2: 3e-13 m); docs/sphere.md.

Conventions (MuJoCo -> hoopjax): the world frame is the plane frame; ``xquat`` is q (scalar first,
plane <- body); a free joint's angular qvel is in the body frame (omega_s = R_s qvel[3:6]); a ball
joint's qpos is q_rel (parent <- child) and its qvel the angular velocity relative to the parent in
the child's frame: q_a = q_s q_rel, omega_a = omega_s + R_a qvel[6:9].
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hoopjax.core import rk4_step
from hoopjax.plants.sphere import Sphere, SphereParams, SphereState

mujoco = pytest.importorskip("mujoco")

# Contact settings (see RESULTS at the bottom). The error is the contact's compliance and scales as
# 1/stiffness: "-1e9 -6e4" gives 1.5e-11 m at the same dt (less stability margin), "-1e7 -1e4" 1.4e-9.
# Keep the damping near critical, b ~ 2 sqrt(k) or more: b = sqrt(k) (e.g. "-1e8 -1e4") chatters.
CONTACT = dict(
    solref="-1e8 -3e4",  # direct stiffness (1/s^2) and damping (1/s), the negative form
    solimp="0.9999 0.9999 0.001 0.5 2",  # constant impedance at MuJoCo's maximum (mjMAXIMP)
    friction="100 0 0",
    condim=3,
)
SOLVER = dict(
    integrator="RK4",
    cone="elliptic",
    solver="Newton",
    tolerance=1e-14,
    iterations=100,
    ls_iterations=50,
    noslip_iterations=100,
    noslip_tolerance=1e-15,
    impratio=1.0,
)


# --------------------------------------------------------------------------------------------------
# small quaternion helpers (scalar first)
def qmul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def qconj(q):
    return np.array([q[0], -q[1], -q[2], -q[3]])


def qrot(q):
    """The rotation matrix of a unit quaternion (numpy; the same formula as dynamics.rotation)."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def axis_angle(axis, angle):
    axis = np.asarray(axis, float)
    axis = axis / np.linalg.norm(axis)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


def attitude_error(qa, qb):
    """The angle (rad) of the rotation between two unit quaternions, per row (by the vector part of
    conj(qa) * qb, accurate for small angles where arccos of the dot product is not)."""
    qa, qb = np.atleast_2d(qa), np.atleast_2d(qb)
    qa = qa / np.linalg.norm(qa, axis=-1, keepdims=True)
    qb = qb / np.linalg.norm(qb, axis=-1, keepdims=True)
    rel = np.array([qmul(qconj(a), b) for a, b in zip(qa, qb, strict=False)])
    return 2 * np.arctan2(np.linalg.norm(rel[:, 1:], axis=-1), np.abs(rel[:, 0]))


# --------------------------------------------------------------------------------------------------
def gravity_vector(params: SphereParams, beta, psi):
    s = np.sin(beta)
    return -params.g * np.array([s * np.cos(psi), s * np.sin(psi), np.cos(beta)])


def build_model(params: SphereParams, beta, psi, dt=2.5e-5, contact=None, solver=None) -> str:
    """The MJCF of the sphere on the incline (beta, psi): world z is the plane's normal, gravity tilted."""
    c = {**CONTACT, **(contact or {})}
    s = {**SOLVER, **(solver or {})}
    g = gravity_vector(params, beta, psi)
    p = jax.tree_util.tree_map(float, params)
    geom = f'condim="{c["condim"]}" friction="{c["friction"]}" solref="{c["solref"]}" solimp="{c["solimp"]}"'
    return f"""
<mujoco model="hoopjax_sphere">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{float(dt)!r}" gravity="{float(g[0])!r} {float(g[1])!r} {float(g[2])!r}"
          integrator="{s["integrator"]}" cone="{s["cone"]}" solver="{s["solver"]}"
          tolerance="{s["tolerance"]!r}" iterations="{s["iterations"]}" ls_iterations="{s["ls_iterations"]}"
          noslip_iterations="{s["noslip_iterations"]}" noslip_tolerance="{s["noslip_tolerance"]!r}"
          impratio="{s["impratio"]!r}">
    <flag energy="enable" warmstart="enable"/>
  </option>
  <worldbody>
    <geom name="plane" type="plane" size="0 0 1" {geom}/>
    <body name="shell" pos="0 0 {p.r!r}">
      <freejoint name="shell"/>
      <inertial pos="0 0 0" mass="{p.m_s!r}" diaginertia="{p.I_s!r} {p.I_s!r} {p.I_s!r}"/>
      <geom name="shell" type="sphere" size="{p.r!r}" {geom}/>
      <body name="pendulum" pos="0 0 0">
        <joint name="gimbal" type="ball" pos="0 0 0"/>
        <inertial pos="0 0 {-p.l!r}" mass="{p.m_a!r}" diaginertia="{p.J_1!r} {p.J_2!r} {p.J_3!r}"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def default_initial_state(params: SphereParams) -> SphereState:
    """A generic full 3-D state: the shell rolling and spinning, the pendulum tilted 35 deg in a
    generic attitude and swinging; numpy float64."""
    q_s = qmul(axis_angle([0.3, -0.5, 0.8], 1.1), axis_angle([1, 0, 0], 0.4))
    q_a = qmul(axis_angle([0, 0, 1], 0.7), qmul(axis_angle([1, 0.4, 0], 0.61), axis_angle([0, 0, 1], -0.3)))
    return SphereState(
        p=np.array([0.0, 0.0]),
        q_s=q_s / np.linalg.norm(q_s),
        q_a=q_a / np.linalg.norm(q_a),
        omega_s=np.array([1.2, -0.8, 2.5]),
        omega_a=np.array([0.9, 1.4, -1.1]),
    )


def to_mujoco(model, data, params: SphereParams, x: SphereState, depth=0.0):
    """Set MuJoCo's qpos/qvel from hoopjax's state (centre lowered by the contact's ``depth``)."""
    R_s, R_a = qrot(x.q_s), qrot(x.q_a)
    e3 = np.array([0.0, 0.0, 1.0])
    data.qpos[0:3] = [x.p[0], x.p[1], params.r - depth]
    data.qpos[3:7] = x.q_s
    data.qpos[7:11] = qmul(qconj(x.q_s), x.q_a)
    # rolling about MuJoCo's contact point (half the depth below the undeformed sphere's surface)
    data.qvel[0:3] = (params.r - depth / 2) * np.cross(x.omega_s, e3)
    data.qvel[3:6] = R_s.T @ x.omega_s
    data.qvel[6:9] = R_a.T @ (x.omega_a - x.omega_s)
    mujoco.mj_forward(model, data)


def from_mujoco(data):
    """(p, centre height, q_s, q_a, omega_s, omega_a) in hoopjax's conventions."""
    q_s = np.array(data.qpos[3:7])
    q_a = qmul(q_s, data.qpos[7:11])
    R_s, R_a = qrot(q_s), qrot(q_a)
    omega_s = R_s @ data.qvel[3:6]
    omega_a = omega_s + R_a @ data.qvel[6:9]
    return np.array(data.qpos[0:2]), data.qpos[2], q_s, q_a, omega_s, omega_a


def equilibrium_depth(model, data, params, beta):
    """The contact depth at rest (the soft contact's static penetration), found by settling."""
    mujoco.mj_resetData(model, data)
    data.qpos[2] = params.r
    for _ in range(4000):
        mujoco.mj_step(model, data)
    return params.r - data.qpos[2]


def run_mujoco(params: SphereParams, beta, psi, x0: SphereState, T=3.0, dt=2.5e-5, every=40):
    """MuJoCo's run, sampled every ``every`` steps, in hoopjax's conventions (and the range of the
    number of contacts)."""
    model = mujoco.MjModel.from_xml_string(build_model(params, beta, psi, dt))
    data = mujoco.MjData(model)
    depth = equilibrium_depth(model, data, params, beta)
    mujoco.mj_resetData(model, data)
    to_mujoco(model, data, params, x0, depth)
    n = round(T / dt)
    rows, contacts = [], set()
    for k in range(n + 1):
        if k % every == 0:
            p, _, q_s, q_a, w_s, w_a = from_mujoco(data)
            rows.append((p, q_s, q_a, w_s, w_a))
            contacts.add(int(data.ncon))
        if k < n:
            mujoco.mj_step(model, data)
    out = {
        name: np.array([r[i] for r in rows])
        for i, name in enumerate(["p", "q_s", "q_a", "omega_s", "omega_a"])
    }
    out["contacts"] = (min(contacts), max(contacts))
    return out


def run_hoopjax(params: SphereParams, beta, psi, x0: SphereState, T=3.0, dt=2.5e-5, every=40):
    """hoopjax's sphere (its plant's field, the core's RK4 step and the plant's retraction, as a
    rollout takes them), float64, sampled every ``every`` steps."""
    params = jax.tree_util.tree_map(jnp.float64, params)
    plant = Sphere(params=params, beta=jnp.float64(beta), psi=jnp.float64(psi))
    tau = jnp.zeros(3)

    def field(x, t):
        return plant.field(x, tau, None, None), None

    def step(x, _):
        x, _ = rk4_step(field, x, 0.0, dt)
        return plant.retract(x), None

    def block(x, _):
        x, _ = jax.lax.scan(step, x, None, length=every)
        return x, x

    x = jax.tree_util.tree_map(jnp.asarray, x0)
    _, xs = jax.jit(lambda x: jax.lax.scan(block, x, None, length=round(T / dt) // every))(x)
    xs = jax.tree_util.tree_map(lambda a0, a: np.concatenate([np.asarray(a0)[None], np.asarray(a)]), x, xs)
    return xs._asdict()


def compare(mj, hj):
    """The largest differences over the run, and the distance rolled."""
    dp = np.linalg.norm(mj["p"] - hj["p"], axis=-1)
    return dict(
        dp_max=float(dp.max()),
        att_a_max=float(attitude_error(mj["q_a"], hj["q_a"]).max()),
        att_s_max=float(attitude_error(mj["q_s"], hj["q_s"]).max()),
        distance=float(np.sum(np.linalg.norm(np.diff(hj["p"], axis=0), axis=-1))),
        contacts=mj["contacts"],
    )


def test_the_sphere_rolls_spins_and_swings_as_mujoco_has_it():
    """3 s of free 3-D motion on a 10 deg incline rising along 30 deg: the path within 1e-8 m
    (measured 1.4e-10), both attitudes within 1e-7 rad, one contact throughout."""
    beta, psi = np.radians(10.0), np.radians(30.0)
    params = SphereParams()
    x0 = default_initial_state(params)
    c = compare(run_mujoco(params, beta, psi, x0), run_hoopjax(params, beta, psi, x0))
    assert c["contacts"] == (1, 1), c
    assert c["distance"] > 5.0, c  # it rolled far (7.5 m), not a test of standing still
    assert c["dp_max"] < 1e-8, c
    assert c["att_a_max"] < 1e-7 and c["att_s_max"] < 1e-7, c
