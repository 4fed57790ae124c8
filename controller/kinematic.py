"""Kinematic law with velocity constraints, (11)-(19).

Inputs   reference (x_d, y_d, theta_d, v_d, w_d, v_d', w_d'), measured pose and velocities
State    phi = (phi1, phi2), the bounded feedback filters (14), phi(0) = 0
Output   virtual velocities nu_r = (v_r, w_r) and their time derivatives

Equations as implemented (beta1 = beta2 = 1 is the paper's law; the default law places the
poles of the linearised loop with faster filters, docs/derivation.md section 2)::

    e = R(theta) (q_d - q),  theta_e wrapped to (-pi, pi]                          (11)
    x_e' = w y_e - v + v_d cos theta_e,  y_e' = -w x_e + v_d sin theta_e,  theta_e' = w_d - w   (12, corrected)
    Gamma = sqrt(1 + x_e^2 + y_e^2),  g = (y_e cos(theta_e/2) - x_e sin(theta_e/2)) / Gamma
    v_r = v_d + phi1,   w_r = w_d + phi2 + sigma3 v_d g                            (13)
    phi1' = beta1 (-phi1 + sigma1 x_e / Gamma),   phi2' = beta2 (-phi2 + sigma2 sin(theta_e/2))   (14)
    sigma1 = 1/(2 k2 beta1),  sigma2 = k1/(4 k3 beta2),  sigma3 = 4/k1              (19)
    V = Gamma - 1 + k1 (1 - cos(theta_e/2)) + k2 phi1^2 + k3 phi2^2                (17)
    V' = -2 k2 beta1 phi1^2 - 2 k3 beta2 phi2^2   (ideal velocity tracking)

v_r' and w_r' are differentiated analytically along (12) with the measured (v, w), so the
torque law needs no numerical differentiation. Standard library only.
"""

from math import cos, pi, sin, sqrt

TWO_PI = 2.0 * pi


def wrap_angle(angle):
    """Angle wrapped to (-pi, pi]: the heading is 2 pi-periodic, so the law turns the short way."""
    angle = angle % TWO_PI
    return angle - TWO_PI if angle > pi else angle


def sigmas(k1, k2, k3):
    """Filter gains (sigma1, sigma2, sigma3) fixed by conditions (19), the paper's unit filter rates."""
    return filter_sigmas(k1, k2, k3, 1.0, 1.0)


def filter_sigmas(k1, k2, k3, beta1, beta2):
    """(sigma1, sigma2, sigma3) of (19) for filters of rates beta1, beta2: the cross terms of V' cancel."""
    return 1.0 / (2.0 * k2 * beta1), k1 / (4.0 * k3 * beta2), 4.0 / k1


def tracking_error(xd, yd, thd, x, y, theta):
    """(x_e, y_e, theta_e) of (11): the pose error in the robot frame."""
    cos_theta, sin_theta = cos(theta), sin(theta)
    dx, dy = xd - x, yd - y
    return cos_theta * dx + sin_theta * dy, -sin_theta * dx + cos_theta * dy, wrap_angle(thd - theta)


def error_rates(xe, ye, theta_e, v, w, vd, wd):
    """(x_e', y_e', theta_e') of the corrected error dynamics (12)."""
    return w * ye - v + vd * cos(theta_e), -w * xe + vd * sin(theta_e), wd - w


def kinematic_law(xe, ye, theta_e, v, w, vd, wd, vd_dot, wd_dot, phi1, phi2, sigma1, sigma2, sigma3):
    """Virtual velocities (13), their derivatives and the filter inputs of (14), the paper's unit rates.

    Returns (v_r, w_r, v_r', w_r', u1, u2) with phi1' = -phi1 + u1, phi2' = -phi2 + u2.
    """
    return kinematic_law_rates(xe, ye, theta_e, v, w, vd, wd, vd_dot, wd_dot, phi1, phi2, sigma1, sigma2, sigma3,
                               1.0, 1.0)


def kinematic_law_rates(xe, ye, theta_e, v, w, vd, wd, vd_dot, wd_dot, phi1, phi2, sigma1, sigma2, sigma3,
                        beta1, beta2):
    """:func:`kinematic_law` with filter rates: phi1' = beta1 (u1 - phi1), phi2' = beta2 (u2 - phi2)."""
    sh, ch = sin(0.5 * theta_e), cos(0.5 * theta_e)
    gamma2 = 1.0 + xe * xe + ye * ye
    gamma = sqrt(gamma2)
    g = (ye * ch - xe * sh) / gamma
    u1, u2 = sigma1 * xe / gamma, sigma2 * sh
    dxe, dye, dtheta_e = error_rates(xe, ye, theta_e, v, w, vd, wd)
    g_dot = ((dye * ch - 0.5 * dtheta_e * ye * sh - dxe * sh - 0.5 * dtheta_e * xe * ch) / gamma
             - g * (xe * dxe + ye * dye) / gamma2)
    vr = vd + phi1
    wr = wd + phi2 + sigma3 * vd * g
    vr_dot = vd_dot + beta1 * (u1 - phi1)
    wr_dot = wd_dot + beta2 * (u2 - phi2) + sigma3 * (vd_dot * g + vd * g_dot)
    return vr, wr, vr_dot, wr_dot, u1, u2


def lyapunov(xe, ye, theta_e, phi1, phi2, k1, k2, k3):
    """V of (17)."""
    return sqrt(1.0 + xe * xe + ye * ye) - 1.0 + k1 * (1.0 - cos(0.5 * theta_e)) + k2 * phi1 * phi1 + k3 * phi2 * phi2
