"""The speed estimate of the damped law: the measured speeds calibrated against the pose, then tracked.

A robot reports its speeds from wheel encoders: counts differenced over one sample, converted with the
wheel radius and track its driver assumes. With 1024 counts per revolution and a 1 ms sample one count is
0.15 m/s of v and 1 rad/s of w, and a track 5 % narrower than assumed scales w by 1.1. Fed into the velocity
loop raw, the quantisation becomes a torque that jumps by several N m from sample to sample, and the scale
error a steady tracking error that no torque-level robustness removes (docs/derivation.md section 17).

State    per channel j in (v, w): the innovation e_j = P_j - p_j of the tracked position, the speed nu_j and
         the acceleration bias b_j; for the calibration the weighted sums D_j, U_j, the factor kappa_j and the
         last sample's measured pose
Inputs   the measured pose (x, y, theta) and speeds (v, w) of a sample, the interval h since the last one,
         the acceleration the law's model expects from its last command
Output   the speeds the law uses, (nu_v, nu_w)
Params   speed_estimate.bandwidth omega (0: the measured speeds as they are), speed_estimate.calibration_time
         T_c (0: no calibration) (controller/parameters.py); the weight D_0 of kappa = 1, as so much travel
         (damped_law.CALIBRATION_WEIGHT)

Equations as implemented, at each sample after the first (the functions that hold them)::

    calibration, from the pose increments against the speed increments        calibration_step
        d_v = cos(theta_m) dx + sin(theta_m) dy  (theta_m the mid heading),  d_w = wrap(theta - theta_prev)
        u_j = nu_m,j h
        D_j = a D_j + sgn(nu_j) d_j,  U_j = a U_j + sgn(nu_j) u_j,  a = exp(-h / T_c)
        kappa_j = (D_j + D_0) / (U_j + D_0), kept within [1/1.5, 1.5]     (kappa_j = 1 until the robot moves)
    tracking observer of P_j = integral of kappa_j nu_m,j, the model's acceleration a_j as input,
    its three poles at z = exp(-omega h)                                         tracker_gains, tracker_step
        r = e + h kappa_j nu_m,j - h nu_j - h^2/2 (a_j + b_j)   (P - p after the prediction)
        nu_j += h (a_j + b_j) + beta/h r,   b_j += gamma/h^2 r,   e = (1 - alpha) r
        alpha = 1 - z^3,  beta = 3/2 (1 - z)^2 (1 + z),  gamma = (1 - z)^3

Summed over many samples, the pose noise and the counts' quantisation telescope (a sum of differences is a
difference), so neither the calibration nor the tracked position accumulates them. The observer sees the
actuator through the model: what the model predicts passes without lag, what it does not (a disturbance,
a heavier robot, an actuator lag) through the three poles. Standard library only.
"""

from math import cos, exp, sin

from .kinematic import wrap_angle

KAPPA_LIMIT = 1.5  # a speed scale error beyond 50 % is a wrong parameter, not a calibration


def calibration_step(d_sum, u_sum, pose_increment, speed_increment, direction, decay):
    """(D, U) after one sample: forgetting ``decay`` = exp(-h / T_c), increments signed by the direction of motion."""
    return decay * d_sum + direction * pose_increment, decay * u_sum + direction * speed_increment


def calibration_factor(d_sum, u_sum, weight):
    """kappa = (D + D_0) / (U + D_0) within [1/KAPPA_LIMIT, KAPPA_LIMIT]: true speed over measured."""
    denominator = u_sum + weight
    if not denominator > 0.0:  # the measured speeds moved against the pose: no information on the scale
        return 1.0
    return min(KAPPA_LIMIT, max(1.0 / KAPPA_LIMIT, (d_sum + weight) / denominator))


def pose_increments(x, y, theta, x_prev, y_prev, theta_prev):
    """(d_v, d_w): the distance moved along the mid heading and the heading turned since the last sample."""
    d_theta = wrap_angle(theta - theta_prev)
    mid = theta_prev + 0.5 * d_theta
    return cos(mid) * (x - x_prev) + sin(mid) * (y - y_prev), d_theta


def tracker_gains(omega, h):
    """(alpha, beta, gamma) of the tracking observer with its three poles at exp(-omega h)."""
    z = exp(-omega * h)
    return 1.0 - z * z * z, 1.5 * (1.0 - z) * (1.0 - z) * (1.0 + z), (1.0 - z) * (1.0 - z) * (1.0 - z)


def tracker_step(innovation, speed, bias, measured, acceleration, h, gains):
    """(e, nu, b) of one channel after the sample that measured ``measured`` (calibrated) over the interval h."""
    alpha, beta, gamma = gains
    driven = acceleration + bias
    r = innovation + h * measured - h * speed - 0.5 * h * h * driven
    return (1.0 - alpha) * r, speed + h * driven + beta / h * r, bias + gamma / (h * h) * r
