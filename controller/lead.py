"""The start-up lead: a part of the damped law's start plan (controller/damped_law.py; docs/derivation.md
section 11, part 5), where no join is planned (controller/join.py).

Where the robot starts facing against a reference that comes towards it, the damped law tracks the
path read ahead, q_d(t + T) with T = lead (1 - tau/merge)^3 over tau = t - t_start < merge and 0 after:
the read-ahead path starts at rest when merge = 3 lead, is never behind the path and is the path from
merge on (C2 there). Its speeds are the path's times 1 + T', its accelerations get v T'' besides::

    merge = max(3 lead, LEAD_MERGE),   r = 1 - tau/merge
    T = lead r^3,   T' = -3 lead r^2/merge,   T'' = 6 lead r/merge^2
    (x_d, y_d, theta_d) at t + T,   (v_d, w_d) (1 + T'),   (v_d', w_d') (1 + T')^2 + (v_d, w_d) T''

Standard library only; ``fmu_src/native/controller/lead.c`` is its C twin.
"""

from math import cos, pi, sin

from .kinematic import wrap_angle
from .trajectories import Sampled

LEAD_STEP = 0.05  # s: the lead is the first multiple of this at which the path point has passed the robot
LEAD_MERGE = 3.0  # s: the shortest time over which the read-ahead path merges with the path


def lead_merge_time(lead):
    """How long after the first sample the read-ahead path of ``lead`` merges with the path."""
    return max(3.0 * lead, LEAD_MERGE)


def faces_against(thd, theta):
    """Whether a robot heading ``theta`` faces against a path heading ``thd`` (|theta_e| > pi/2): the start-up
    lead's condition."""
    return abs(wrap_angle(thd - theta)) > 0.5 * pi


def passed(xd, yd, thd, x, y):
    """Whether the path point (x_d, y_d) with heading theta_d lies at or beyond the robot at (x, y) along the
    path's heading: it moves away from the robot."""
    return (xd - x) * cos(thd) + (yd - y) * sin(thd) >= 0.0


def start_lead(trajectory, t, x, y, theta, lead_max):
    """The lead of a run whose first sample at t finds the robot at (x, y, theta): 0 unless the robot faces
    against the path (|theta_e| > pi/2) in front of the path point (which then comes towards it); then the
    first multiple of LEAD_STEP at which the path point has passed it, at most ``lead_max``. 0 on a sampled
    path shorter than the merge of ``lead_max``."""
    if not lead_max > 0.0 or isinstance(trajectory, Sampled) and t + lead_merge_time(lead_max) > trajectory.t_end:
        return 0.0
    xd, yd, thd = trajectory.sample(t)[:3]
    if not faces_against(thd, theta) or passed(xd, yd, thd, x, y):
        return 0.0
    k = 1
    while k * LEAD_STEP < lead_max:
        xd, yd, thd = trajectory.sample(t + k * LEAD_STEP)[:3]
        if passed(xd, yd, thd, x, y):
            break
        k += 1
    return min(k * LEAD_STEP, lead_max)


def read_ahead(trajectory, t, since_start, lead, heading=None):
    """``trajectory.sample(t, heading)`` read ahead by the lead's T at ``since_start`` after the first sample."""
    merge = lead_merge_time(lead)
    if not since_start < merge:
        return trajectory.sample(t, heading)
    r = 1.0 - since_start / merge
    ahead, rate, curvature = lead * r * r * r, -3.0 * lead * r * r / merge, 6.0 * lead * r / (merge * merge)
    xd, yd, thd, vd, wd, vd_dot, wd_dot = trajectory.sample(t + ahead, heading)
    pace = 1.0 + rate
    return (xd, yd, thd, vd * pace, wd * pace, vd_dot * pace * pace + vd * curvature,
            wd_dot * pace * pace + wd * curvature)
