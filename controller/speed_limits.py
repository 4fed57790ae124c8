"""Speed limiter and linear-first torque allocation near v_max: two parts of the damped law
(controller/damped_law.py; docs/derivation.md section 8, change 3).

While both wheels saturate in opposite directions (turning), per-wheel clipping deletes the common
mode of the command, so nothing brakes the robot against the disturbance and |v| passes v_max. The
speed limiter cuts the commanded linear acceleration; the allocation keeps the linear part of a command
above the limit before its turning part, blended in over a speed band so that the command stays
continuous in v::

    a_v = max(-g (v_max + v), min(g (v_max - v), a_v))                  v' <= g (v_max - v): |v| stays below v_max
    c = sat(tau_R + tau_L)/2 to +-tau_max,  d = (tau_R - tau_L)/2 cut to +-(tau_max - |c|)
    q = min(1, max(0, (|v| - v_max + band)/band, 1 - |v_d|/STOPPED_SPEED))
    tau = tau + q ((c + d, c - d) - tau)                                 only where |tau| > tau_max at a wheel

Params   g (1/s, limit.speed_rate), band (m/s, limit.speed_band), v_max (m/s, limit.v_max), tau_max (N m).
The weight is also 1 where the reference comes to rest (|v_d| < STOPPED_SPEED): at a stop holding the
place comes before turning. Standard library only; ``fmu_src/native/controller/speed_limits.c`` is its C twin.
"""

from .trajectories import STOPPED_SPEED


def speed_limited(a_v, v, v_max, rate):
    """a_v cut so that v' <= rate (v_max - v) and v' >= -rate (v_max + v): |v| cannot pass v_max
    while the actuator delivers the command."""
    return max(-rate * (v_max + v), min(rate * (v_max - v), a_v))


def linear_first(tau_r, tau_l, tau_max):
    """(tau_r, tau_l) within +-tau_max keeping the common mode (linear acceleration) before the
    differential (turning): per-wheel clipping of a turning command above the limit loses the former."""
    common, differential = 0.5 * (tau_r + tau_l), 0.5 * (tau_r - tau_l)
    common = max(-tau_max, min(tau_max, common))
    room = tau_max - abs(common)
    differential = max(-room, min(room, differential))
    return common + differential, common - differential


def linear_first_weight(v, vd, v_max, band):
    """q in [0, 1]: how much of the linear-first command replaces the command, at speed v and reference speed v_d."""
    return min(1.0, max(0.0, (abs(v) - v_max + band) / band, 1.0 - abs(vd) / STOPPED_SPEED))


def linear_first_blend(tau_r, tau_l, weight, tau_max):
    """The command (tau_r, tau_l) moved by ``weight`` towards its :func:`linear_first` allocation."""
    first_r, first_l = linear_first(tau_r, tau_l, tau_max)
    return tau_r + weight * (first_r - tau_r), tau_l + weight * (first_l - tau_l)
