"""Differential-drive robot: kinematics (2), dynamics (5), saturation (34), disturbances.

State     q = (x, y, theta) [m, m, rad], nu = (v, w) [m/s, rad/s]
Input     tau = (tau_right, tau_left) [N.m], the torques applied at the wheels
Outputs   the state, the applied (saturated) torque, the disturbance acting in (5)

Equations as implemented (centre of mass on the wheel axle, so Vbar has only friction)::

    x' = v cos(theta)      y' = v sin(theta)      theta' = w                      (2)
    net_i = tau_i - f * wheel_speed_i - tau_d_i,   wheel_speed = ((v + b w)/r, (v - b w)/r)
    v' = (net_right + net_left) / (r m)            w' = b (net_right - net_left) / (r I)

This is Newton-Euler for the body (force (net_R + net_L)/r, yaw torque b (net_R - net_L)/r).
It is (5), Mbar nu' + Vbar nu + tau_d = tau with Mbar = (r/2) [[m, I/b], [m, -I/b]],
written the other way round; the controller builds Mbar itself, and the tests check that
the two agree.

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


def saturate(tau, tau_max):
    """Wheel-torque saturation (34)."""
    return tau_max if tau > tau_max else (-tau_max if tau < -tau_max else tau)


class Coefficients:
    """Constants of the dynamics, computed once from the plant parameters."""

    __slots__ = ("inv_rm", "b_over_ri", "f_over_r", "b", "half_r", "inv_b", "torque_scale", "force_scale")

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


def _disturbance(ct, st, cos_theta, sin_theta, c):
    force = c.force_scale * (ct * cos_theta + sin_theta)
    yaw = c.force_scale * st * c.inv_b
    return (c.torque_scale * ct + c.half_r * (force + yaw),
            c.torque_scale * st + c.half_r * (force - yaw))


def disturbance(t, theta, c):
    """Total disturbance (tau_d_right, tau_d_left) in N.m acting in (5) at time t."""
    return _disturbance(cos(t), sin(t), cos(theta), sin(theta), c)


def rates(cos_t, sin_t, cos_theta, sin_theta, v, w, tau_r, tau_l, c):
    """(x', y', v', w') given cos and sin of t and theta (theta' = w needs no evaluation).

    The integrator calls this form: its stages share the time trigonometry, and the heading's
    serves the kinematics and the projected force (the C twin also takes the first stage's from
    the end of the last step, the same values)."""
    d_r, d_l = _disturbance(cos_t, sin_t, cos_theta, sin_theta, c)
    bw = c.b * w
    net_r = tau_r - c.f_over_r * (v + bw) - d_r
    net_l = tau_l - c.f_over_r * (v - bw) - d_l
    return v * cos_theta, v * sin_theta, (net_r + net_l) * c.inv_rm, (net_r - net_l) * c.b_over_ri


def derivatives(t, theta, v, w, tau_r, tau_l, c):
    """(x', y', theta', v', w') for the applied torques held over the step."""
    dx, dy, dv, dw = rates(cos(t), sin(t), cos(theta), sin(theta), v, w, tau_r, tau_l, c)
    return dx, dy, w, dv, dw
