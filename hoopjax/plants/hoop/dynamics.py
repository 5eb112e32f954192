r"""Closed-form equations of motion of the hoop robot (paper, Section III).

Conventions (docs/model.md): ``e_1`` runs along the incline, ``e_2`` along its
outward normal; gravity is ``-g (sin(beta) e_1 + cos(beta) e_2)``. The hoop
centre sits at ``(o, r)``, rolling gives ``o_dot = -r omega``, and the actuator
centre of mass sits at ``(o + l sin(theta_a), r - l cos(theta_a))``, so
``theta_a = 0`` puts it straight below the hoop centre. With
``J = I_a + m_a l^2`` and ``M = m_h + m_a``:

.. math::

    \mathbb{I}(\theta_a) = I_h + M r^2 - \frac{(m_a r l)^2}{J}\cos^2\theta_a

    \mathbb{I}\dot\omega = -m_a r l \sin\theta_a\,\omega_a^2 + \tau_g^\omega + \tau_u

    \mathbb{I}\dot\omega_a = -\frac{(m_a r l)^2}{J}\sin\theta_a\cos\theta_a\,\omega_a^2
        + \tau_g^{\omega_a} + B(\theta_a)\,\tau_u

    \tau_u = \frac{J - m_a r l\cos\theta_a}{J}\,\tau

where ``tau`` is the physical internal torque (the motor's), ``tau_g^omega``,
``tau_g^{omega_a}`` and ``B`` as printed in the paper. These formulas were
checked against :mod:`hoopjax.model.lagrangian` (autodiff of the Lagrangian)
and agree to round-off; the Newton-Euler hoop equation printed just before
them has a sign typo in ``f_lambda1`` (docs/model.md, item P1).

Every function is pure and elementwise, so it broadcasts over batched
parameters and states.
"""

from __future__ import annotations

from hoopjax.core import trig
from hoopjax.plants.hoop._params import PlantParams


def total_mass(p: PlantParams):
    """M = m_h + m_a."""
    return p.m_h + p.m_a


def actuator_inertia(p: PlantParams):
    """J = I_a + m_a l^2, the actuator's inertia about the hoop centre."""
    return p.I_a + p.m_a * p.l**2


def coupling(p: PlantParams):
    """m_a r l, the hoop/actuator inertial coupling coefficient."""
    return p.m_a * p.r * p.l


def hoop_inertia(p: PlantParams, theta_a):
    """The reduced hoop inertia I(theta_a) of Section III."""
    c = trig.cos(theta_a)
    return p.I_h + total_mass(p) * p.r**2 - coupling(p) ** 2 / actuator_inertia(p) * c**2


def hoop_inertia_derivative(p: PlantParams, theta_a):
    """dI/dtheta_a = (m_a r l)^2 sin(2 theta_a) / J."""
    return coupling(p) ** 2 / actuator_inertia(p) * trig.sin(2.0 * theta_a)


def christoffel(p: PlantParams, theta_a):
    """Gamma^1_11 = I'(theta_a) / (2 I(theta_a)), the Levi-Civita connection on S (Appendix)."""
    return hoop_inertia_derivative(p, theta_a) / (2.0 * hoop_inertia(p, theta_a))


def gravity_torque_hoop(p: PlantParams, theta_a, beta):
    """tau_g^omega = r M g sin(beta) - m_a^2 r l^2 g cos(theta_a) sin(theta_a + beta) / J."""
    return p.r * total_mass(p) * p.g * trig.sin(beta) - (
        p.m_a**2 * p.r * p.l**2 * p.g / actuator_inertia(p)
    ) * trig.cos(theta_a) * trig.sin(theta_a + beta)


def gravity_torque_actuator(p: PlantParams, theta_a, beta):
    """tau_g^{omega_a} = (m_a r l cos(theta_a)/J) tau_g^omega - I(theta_a) m_a g l sin(theta_a + beta)/J."""
    J = actuator_inertia(p)
    return (
        coupling(p) * trig.cos(theta_a) / J * gravity_torque_hoop(p, theta_a, beta)
        - hoop_inertia(p, theta_a) * p.m_a * p.g * p.l * trig.sin(theta_a + beta) / J
    )


def input_map(p: PlantParams, theta_a):
    """tau_u / tau = (J - m_a r l cos(theta_a)) / J: motor torque to hoop-equation input."""
    J = actuator_inertia(p)
    return (J - coupling(p) * trig.cos(theta_a)) / J


def input_gain(p: PlantParams, theta_a):
    """B(theta_a) = m_a r l cos(theta_a)/J - I(theta_a)/(J - m_a r l cos(theta_a))."""
    J = actuator_inertia(p)
    k = coupling(p) * trig.cos(theta_a)
    return k / J - hoop_inertia(p, theta_a) / (J - k)


def accelerations(p: PlantParams, beta, theta_a, omega_a, tau):
    """(omega_dot, omega_a_dot) from the paper's closed form, given the motor torque ``tau``.

    The hoop's own angular velocity does not enter: the kinetic energy depends
    on configuration only through theta_a, and its omega-omega_a cross terms
    cancel in the Euler-Lagrange equations.
    """
    inertia = hoop_inertia(p, theta_a)
    tau_u = input_map(p, theta_a) * tau
    s, c = trig.sin(theta_a), trig.cos(theta_a)
    k = coupling(p)
    omega_dot = (-k * s * omega_a**2 + gravity_torque_hoop(p, theta_a, beta) + tau_u) / inertia
    omega_a_dot = (
        -(k**2) / actuator_inertia(p) * s * c * omega_a**2
        + gravity_torque_actuator(p, theta_a, beta)
        + input_gain(p, theta_a) * tau_u
    ) / inertia
    return omega_dot, omega_a_dot


def loaded_accelerations(p: PlantParams, beta, theta_a, omega_a, tau, hoop_torque=None, rotor_inertia=None):
    r"""(omega_dot, omega_a_dot) with an external torque on the hoop and a geared rotor.

    ``hoop_torque`` is a generalized force on the hoop angle only (rolling
    resistance). With the mass matrix
    ``M_0 = [[A, -k c], [-k c, J]]`` (``A = I_h + M r^2``, ``c = cos(theta_a)``,
    ``det M_0 = J I(theta_a)``) it adds

    .. math:: \Delta\dot\omega = Q/\mathbb{I}, \qquad \Delta\dot\omega_a = \frac{k c}{J}\,Q/\mathbb{I}.

    ``rotor_inertia`` ``j_r = N^2 J_m`` is a motor rotor geared to the joint: it
    adds ``1/2 j_r (omega - omega_a)^2`` to the kinetic energy, a constant
    ``R = j_r [[1, -1], [-1, 1]]`` to the mass matrix and no Coriolis terms. If
    ``M_0 qdd_0 = F`` is the motion without it, ``(M_0 + R) qdd = F`` gives

    .. math:: \ddot q = \ddot q_0 - \frac{j_r\,(\dot\omega_0 - \dot\omega_{a0})}{D}\,(J - k c,\; k c - A),
              \qquad D = (A + j_r)(J + j_r) - (k c + j_r)^2 .

    Both derivations are checked against :func:`hoopjax.model.lagrangian.accelerations`.
    With both arguments None this is :func:`accelerations`, operation for operation.
    """
    omega_dot, omega_a_dot = accelerations(p, beta, theta_a, omega_a, tau)
    if hoop_torque is None and rotor_inertia is None:
        return omega_dot, omega_a_dot
    J = actuator_inertia(p)
    kc = coupling(p) * trig.cos(theta_a)
    if hoop_torque is not None:
        per_inertia = hoop_torque / hoop_inertia(p, theta_a)
        omega_dot = omega_dot + per_inertia
        omega_a_dot = omega_a_dot + kc / J * per_inertia
    if rotor_inertia is not None:
        A = p.I_h + total_mass(p) * p.r**2
        det = (A + rotor_inertia) * (J + rotor_inertia) - (kc + rotor_inertia) ** 2
        scale = rotor_inertia * (omega_dot - omega_a_dot) / det
        omega_dot, omega_a_dot = omega_dot - scale * (J - kc), omega_a_dot - scale * (kc - A)
    return omega_dot, omega_a_dot
