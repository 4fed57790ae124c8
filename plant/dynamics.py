"""Differential-drive robot: kinematics (2), dynamics (5), saturation (34), disturbances, wheel friction.

State     q = (x, y, theta) [m, m, rad], nu = (v, w) [m/s, rad/s]
Input     tau = (tau_right, tau_left) [N.m], the torques applied at the wheels
Outputs   the state, the applied (saturated) torque, the disturbance acting in (5)

Equations as implemented (centre of mass on the wheel axle, so Vbar has only friction)::

    x' = v cos(theta)      y' = v sin(theta)      theta' = w                      (2)
    wheel speeds  omega_R = (v + b w)/r,   omega_L = (v - b w)/r
    G_i = tau_i - f omega_i - tau_d_i                 (the wheel torque net of viscous friction and disturbance)
    net_i = G_i - F_i                                 (F_i: Coulomb friction, 0 when robot.coulomb_friction = 0)
    v' = (net_right + net_left) / (r m)            w' = b (net_right - net_left) / (r I)

This is Newton-Euler for the body (force (net_R + net_L)/r, yaw torque b (net_R - net_L)/r).
It is (5), Mbar nu' + Vbar nu + tau_d = tau with Mbar = (r/2) [[m, I/b], [m, -I/b]],
written the other way round; the controller builds Mbar itself, and the tests check that
the two agree.

Coulomb friction, C at each wheel (stick-slip; docs/derivation.md section 1)::

    a turning wheel:     F_i = C sign(omega_i)
    a wheel at rest:     F_i = G_i - net_i, with net_i what keeps omega_i' = 0, while |F_i| <= C;
                         beyond, the wheel breaks away: F_i = C sign(G_i - net_i)
    one wheel at rest:   net_rest = kappa net_turning,   kappa = (b^2/(r I) - 1/(r m)) / (b^2/(r I) + 1/(r m))
    both at rest:        net_R = net_L = 0

The mode of each wheel (turning one way, the other, or at rest) is :func:`friction_mode`'s, decided at
the start of each integration step and held over it; the integrator (plant/robot.py) locates a wheel that
stops within a step, so the model is as accurate at any step as the friction-free one.

Disturbance acting in (5), in wheel-torque coordinates::

    tau_d = a_t [0.1 cos t, 0.1 sin t]
          + a_f (S^T B)^-1 S^T [0.1 cos t, 0.1, 0.1 sin t]^T                       (4)
    (S^T B)^-1 S^T F_q = (r/2) [F + N/b, F - N/b],   F = F_x cos(theta) + F_y sin(theta),  N = F_theta

The second term is the paper's three-component "pose disturbance", read as a generalized
force in the q-space dynamics (1): projected, it depends on theta (docs/derivation.md).
Only the standard library is used: this module runs inside the plant FMU step.
"""

from math import cos, sin

PAPER_TORQUE_AMPLITUDE = 0.1  # N.m, tau_d = [0.1 cos t, 0.1 sin t]
PAPER_FORCE_AMPLITUDE = 0.1  # N and N.m, tau_d' = [0.1 cos t, 0.1, 0.1 sin t]
NO_FRICTION = None  # the mode of a plant without Coulomb friction: net_i = G_i


def saturate(tau, tau_max):
    """Wheel-torque saturation (34)."""
    return tau_max if tau > tau_max else (-tau_max if tau < -tau_max else tau)


class Coefficients:
    """Constants of the dynamics, computed once from the plant parameters."""

    __slots__ = ("inv_rm", "b_over_ri", "f_over_r", "b", "half_r", "inv_b", "torque_scale", "force_scale",
                 "coulomb", "kappa")

    def __init__(self, params):
        m, inertia = params["robot.mass"], params["robot.inertia"]
        r, b = params["robot.wheel_radius"], params["robot.half_track"]
        self.inv_rm = 1.0 / (r * m)
        self.b_over_ri = b / (r * inertia)
        self.f_over_r = params["robot.wheel_friction"] / r
        self.b = b
        self.half_r = 0.5 * r
        self.inv_b = 1.0 / b
        self.torque_scale = params["disturbance.torque_scale"] * PAPER_TORQUE_AMPLITUDE
        self.force_scale = params["disturbance.force_scale"] * PAPER_FORCE_AMPLITUDE
        self.coulomb = params["robot.coulomb_friction"]
        yaw = b * self.b_over_ri  # b^2/(r I): a wheel torque's share of the yaw acceleration, per metre of b
        self.kappa = (yaw - self.inv_rm) / (yaw + self.inv_rm)


def _disturbance(ct, st, cos_theta, sin_theta, c):
    force = c.force_scale * (ct * cos_theta + sin_theta)
    yaw = c.force_scale * st * c.inv_b
    return (c.torque_scale * ct + c.half_r * (force + yaw),
            c.torque_scale * st + c.half_r * (force - yaw))


def disturbance(t, theta, c):
    """Total disturbance (tau_d_right, tau_d_left) in N.m acting in (5) at time t."""
    return _disturbance(cos(t), sin(t), cos(theta), sin(theta), c)


def _sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def coulomb(g_r, g_l, mode, c):
    """(net_R, net_L): the wheel torques G after Coulomb friction, for the wheels' ``mode``.

    ``mode`` is (s_R, s_L): +-1 for a wheel turning that way (it loses C), 0 for a wheel at rest, whose
    friction holds it (the other wheel's net torque, through kappa, is what reaches the body)."""
    s_r, s_l = mode
    if s_r and s_l:
        return g_r - c.coulomb * s_r, g_l - c.coulomb * s_l
    if s_r:
        net_r = g_r - c.coulomb * s_r
        return net_r, c.kappa * net_r
    if s_l:
        net_l = g_l - c.coulomb * s_l
        return c.kappa * net_l, net_l
    return 0.0, 0.0


def rates(cos_t, sin_t, cos_theta, sin_theta, v, w, tau_r, tau_l, c, mode=NO_FRICTION):
    """(x', y', v', w') given cos and sin of t and theta (theta' = w needs no evaluation).

    The integrator calls this form: its stages share the time trigonometry, and the heading's
    serves the kinematics and the projected force (the C twin also takes the first stage's from
    the end of the last step, the same values). ``mode``: the wheels' Coulomb friction mode
    (:func:`friction_mode`), or NO_FRICTION."""
    d_r, d_l = _disturbance(cos_t, sin_t, cos_theta, sin_theta, c)
    bw = c.b * w
    net_r = tau_r - c.f_over_r * (v + bw) - d_r
    net_l = tau_l - c.f_over_r * (v - bw) - d_l
    if mode is not NO_FRICTION:
        net_r, net_l = coulomb(net_r, net_l, mode, c)
    return v * cos_theta, v * sin_theta, (net_r + net_l) * c.inv_rm, (net_r - net_l) * c.b_over_ri


def friction_mode(cos_t, sin_t, cos_theta, sin_theta, v, w, tau_r, tau_l, c):
    """The wheels' Coulomb friction mode (s_R, s_L) at this instant: the sign of each wheel's speed, and
    for a wheel at rest 0 if friction can hold it, else the way it breaks away.

    A wheel at rest is held when the friction that keeps it at rest is at most C; one that needs more
    turns the way that friction would have pushed against. Two passes decide both wheels: the second
    sees the first wheel that broke away."""
    bw = c.b * w
    s_r, s_l = _sign(v + bw), _sign(v - bw)
    if s_r and s_l:
        return s_r, s_l
    d_r, d_l = _disturbance(cos_t, sin_t, cos_theta, sin_theta, c)
    g_r = tau_r - c.f_over_r * (v + bw) - d_r
    g_l = tau_l - c.f_over_r * (v - bw) - d_l
    for _ in range(2):
        net_r, net_l = coulomb(g_r, g_l, (s_r, s_l), c)
        held_r, held_l = g_r - net_r, g_l - net_l  # the friction a wheel at rest needs
        released = False
        if not s_r and abs(held_r) > c.coulomb:
            s_r, released = _sign(held_r), True
        if not s_l and abs(held_l) > c.coulomb:
            s_l, released = _sign(held_l), True
        if not released:
            break
    return s_r, s_l


def derivatives(t, theta, v, w, tau_r, tau_l, c):
    """(x', y', theta', v', w') for the applied torques held over the step (no Coulomb friction: Model
    Exchange refuses it)."""
    dx, dy, dv, dw = rates(cos(t), sin(t), cos(theta), sin(theta), v, w, tau_r, tau_l, c)
    return dx, dy, w, dv, dw
