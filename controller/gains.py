"""Gains for a reference: the closed-form choice of a kinematic law's gains that meets (25) for it.

A scenario that sets no gains for the law it runs gets these (cosim/config/scenario.py), and the
damped law's defaults in the parameter table are this choice for the table's default reference.
It takes milliseconds: the reference's bounds (controller/check.py, ``trajectory_bounds``) and the
limits in, gains out, no simulation; ``wmr-cosim tune`` is the way to make them fast.

With the bounds (v_d_min, v_d_max, w_d_max, a_vd_max, a_wd_max), the limits and a margin m (every
row of (25) holds by m of its bound), in the sigma of (19) (docs/derivation.md, "Gains for your path")::

    sigma1 = min((1 - m) v_max - v_d_max, v_d_min - (1 + m) v_min)          (25.1), (25.2): the catch-up speed
    damped: beta1 = 6 sigma1, 12 sigma1^2 <= (1 - m) a_v - a_vd_max        (25.4); along the path
            s^2 + beta1 s + beta1 sigma1: poles -1.27 and -4.73 sigma1 (overdamped: the filter phi1
            follows x_e faster than at critical damping, 4 sigma1, which far starts measured slower)
            beta2 = 3 p, sigma2 = 16 p / 9, sigma3 v^2 = p^2 / 3             across it, at the slowest speed v:
            s^3 + beta2 s^2 + (beta2 sigma2 / 2 + sigma3 v^2) s + beta2 sigma3 v^2 = (s + p)^3
    paper:  beta = 1: sigma1 <= 1/4 (a double pole at -1/2 along the path), and across it the triple pole
            at -1/3 (sigma2 = 16/27, sigma3 v^2 = 1/27), both scaled down until (25.3), (25.5) hold

p is the largest that (25.3) and (25.5) allow (each a quadratic in p), at most P_MAX. The gains are
rounded to three significant digits: the rates to the nearest, then k1, k2, k3 from the sigmas and
the rounded rates, upwards, so that every sigma and every product beta_i sigma_i only shrinks and the
rounded gains meet (25) by m still. Standard library only.
"""

import math

from .parameters import LAW_GAINS

BETA1_PER_SIGMA1 = 6.0
P_MAX = 1.2  # 1/s: the lateral triple pole of docs/derivation.md section 8; faster is not faster under 0.7 N m
MARGIN = 0.02  # of each bound: sigma1 is the catch-up speed, and each 0.01 m/s of it costs far starts time
DIGITS = 3


def _round(x):
    return float(f"{x:.{DIGITS}g}")


def _round_up(x):
    """x rounded up to three significant digits."""
    r = _round(x)
    return r if r >= x else _round(r + 10.0 ** (math.floor(math.log10(r)) - DIGITS + 1))


def _positive_root(a, b, c):
    """The positive root of a p^2 + b p - c = 0 (a, b, c > 0)."""
    return (-b + math.sqrt(b * b + 4.0 * a * c)) / (2.0 * a)


def closed_form(law, bounds, limits, margin=MARGIN):
    """The gains of ``law`` ('damped' or 'paper') for a reference with ``bounds`` (a check.TrajectoryBounds).

    ``limits`` is a dict with the parameter table's ``limit.*`` values (a resolved controller parameter
    set will do). Returns {parameter name: value}, or None where no gains can meet (25) with the margin
    (the reference does not fit between the limits: the check of (25) then names the row and the limit).
    """
    m = margin
    v_min, v_max, w_max = limits["limit.v_min"], limits["limit.v_max"], limits["limit.w_max"]
    a_v, a_w = limits["limit.a_v"], limits["limit.a_w"]
    b = bounds
    sigma1 = min((1.0 - m) * v_max - b.v_d_max, b.v_d_min - (1.0 + m) * v_min)
    room_a_v = (1.0 - m) * a_v - b.a_vd_max
    room_w = (1.0 - m) * w_max - b.w_d_max
    if sigma1 <= 0.0 or room_a_v <= 0.0 or room_w <= 0.0:
        return None
    # the lateral pole placement holds at the slowest cruising speed, faster elsewhere (a reference that
    # never cruises has v_d_min = inf: its fastest speed is its slowest)
    v = max(min(b.v_d_min, b.v_d_max), v_min)
    if law == "damped":
        sigma1 = min(sigma1, math.sqrt(room_a_v / (2.0 * BETA1_PER_SIGMA1)))
        beta1 = BETA1_PER_SIGMA1 * sigma1
        room_a_w = (1.0 - m) * a_w - b.a_wd_max - 7.0 * b.v_d_max - 3.0 * sigma1 - b.w_d_max
        if room_a_w <= 0.0:
            return None
        lateral = b.v_d_max / (3.0 * v * v)  # sigma3 v_d_max / p^2
        p = min(P_MAX,
                _positive_root(lateral, 16.0 / 9.0, room_w),  # (25.3): sigma2 + sigma3 v_d_max <= room_w
                _positive_root(32.0 / 3.0 + 3.0 * lateral, 16.0 / 3.0, room_a_w))  # (25.5)
        beta2, sigma2, sigma3 = 3.0 * p, 16.0 * p / 9.0, p * p / (3.0 * v * v)
    elif law == "paper":
        beta1 = beta2 = 1.0
        sigma1 = min(sigma1, 0.25, room_a_v / 2.0)
        room_a_w = (1.0 - m) * a_w - b.a_wd_max - 7.0 * b.v_d_max - 3.0 * sigma1 - b.w_d_max
        if room_a_w <= 0.0:
            return None
        sigma2, sigma3 = 16.0 / 27.0, 1.0 / (27.0 * v * v)
        # (25.3) and (25.5) are linear in (sigma2, sigma3): scale both by the largest factor they allow
        scale = min(1.0, room_w / (sigma2 + sigma3 * b.v_d_max),
                    room_a_w / (5.0 * sigma2 + 3.0 * sigma3 * b.v_d_max))
        sigma2, sigma3 = scale * sigma2, scale * sigma3
    else:
        raise ValueError(f"no closed-form gains for law {law!r}: (25) is of the kinematic laws damped and paper")
    beta1, beta2 = _round(beta1), _round(beta2)
    k1 = _round_up(4.0 / sigma3)
    values = (k1, _round_up(1.0 / (2.0 * sigma1 * beta1)), _round_up(k1 / (4.0 * sigma2 * beta2)), beta1, beta2)
    return dict(zip(LAW_GAINS[law], values))
