"""Parameter check: conditions (19) and (25) of the velocity-constrained kinematic law.

Given the limits of Hypothesis 1 (v_min, v_max, w_max, a_v, a_w) and the bounds of a reference
trajectory (8)-(10), the virtual velocities (13) respect the limits if::

    v_d_max + sigma1 <= v_max                                                   (25.1)
    v_d_min - sigma1 >= v_min                                                   (25.2)
    w_d_max + sigma2 + sigma3 v_d_max <= w_max                                  (25.3)
    a_vd_max + 2 beta1 sigma1 <= a_v                                            (25.4)
    a_wd_max + 7 v_d_max + 3 sigma1 + (2 beta2 + 3) sigma2 + 3 sigma3 v_d_max + w_d_max <= a_w   (25.5)

with sigma from (19), which makes V' of (17) negative semi-definite; beta1 = beta2 = 1 is the
paper's (|phi_i'| <= 2 beta_i sigma_i is where the rates enter). Positivity of the gains is
enforced by the parameter table. The trajectory bounds are the extremes over samples of the
run, v_d_min where the reference cruises if it stops (docs/derivation.md, "References that
stop"); two rows check that a sampled (CSV) reference covers the run. Three more rows compare a_v
and a_w with what the actuators can deliver: the torque limit gives at most
A_v = 2 tau_max / (r m) and A_w = 2 b tau_max / (r I), shared as |v'|/A_v + |w'|/A_w <= 1
(2.8 m/s2 and 0.53 rad/s2 for the nominal robot). They are informational, logged as warnings
naming the physical limit: (25) bounds only the virtual velocities, not what the torque allows.
"""

import logging
import math
from collections import namedtuple

from . import trajectories
from .kinematic import filter_sigmas
from .parameters import filter_rates, resolve

log = logging.getLogger(__name__)

Condition = namedtuple("Condition", "label expression value bound kind enforced")
TrajectoryBounds = namedtuple("TrajectoryBounds", "v_d_max v_d_min w_d_max a_vd_max a_wd_max stops", defaults=(False,))


class ConstraintError(ValueError):
    """A parameter set that violates a condition of (25)."""


# (25.1)-(25.5): label, expression, kind, the limit it bounds by, and what the law does when a
# reference sample breaks it (trajectory.kind = 'input', checked sample by sample in the controller)
REFERENCE_CONDITIONS = (
    ("(25.1)", "v_d_max + sigma1 <= v_max", "<=", "limit.v_max", "the virtual speed v_r = v_d + phi1 may pass v_max"),
    ("(25.2)", "v_d_min - sigma1 >= v_min", ">=", "limit.v_min",
     "v_r may fall below v_min, and the lateral correction, proportional to v_d, weakens (none at v_d = 0)"),
    ("(25.3)", "w_d_max + sigma2 + sigma3 v_d_max <= w_max", "<=", "limit.w_max", "w_r may pass w_max"),
    ("(25.4)", "a_vd_max + 2 beta1 sigma1 <= a_v", "<=", "limit.a_v",
     "v_r' may pass a_v, so the torque command saturates sooner (anti-windup and the auxiliary system act)"),
    ("(25.5)", "a_wd_max + 7 v_d_max + 3 sigma1 + (2 beta2 + 3) sigma2 + 3 sigma3 v_d_max + w_d_max <= a_w", "<=",
     "limit.a_w", "w_r' may pass a_w, so the torque command saturates sooner (anti-windup and the auxiliary system act)"),
)


STOPS_NOTE = " (v_d_min where the reference cruises: it stops)"


def condition_values(b, s1, s2, s3, beta1, beta2):
    """The left-hand sides of (25.1)-(25.5) for the trajectory bounds ``b`` (:data:`TrajectoryBounds`)."""
    return (b.v_d_max + s1, b.v_d_min - s1, b.w_d_max + s2 + s3 * b.v_d_max, b.a_vd_max + 2.0 * beta1 * s1,
            b.a_wd_max + 7.0 * b.v_d_max + 3.0 * s1 + (2.0 * beta2 + 3.0) * s2 + 3.0 * s3 * b.v_d_max + b.w_d_max)


class SampleCheck:
    """(25.1)-(25.5) for one reference sample at a time, with the limits and sigmas of parameters ``p``.

    A reference that arrives sample by sample cannot be certified offline; each sample is checked
    against the bounds the gains were certified for (the bounds of one sample: v_d_max = v_d_min = v_d,
    w_d_max = |w_d|, ...). ``excursions`` is the bit set of the conditions the last sample broke, so
    that an excursion is reported once, when it begins.
    """

    def __init__(self, p):
        self.rates = filter_rates(p)
        self.sigmas = filter_sigmas(p["gain.k1"], p["gain.k2"], p["gain.k3"], *self.rates)
        self.bounds = tuple(p[limit] for _, _, _, limit, _ in REFERENCE_CONDITIONS)

    def __call__(self, t, vd, wd, vd_dot, wd_dot, excursions):
        """(bit set of the broken conditions, message for those that begin at this sample or None)."""
        w, a_v, a_w = abs(wd), abs(vd_dot), abs(wd_dot)
        values = condition_values(TrajectoryBounds(vd, vd, w, a_v, a_w), *self.sigmas, *self.rates)
        broken, begun = 0, []
        for i, (value, bound, (label, expression, kind, _, consequence)) in enumerate(
                zip(values, self.bounds, REFERENCE_CONDITIONS)):
            excess = value - bound if kind == "<=" else bound - value
            if excess > 0.0:
                broken |= 1 << i
                if not excursions & (1 << i):
                    begun.append(f"{label} {expression} broken by {excess:.3g} ({value:.6g} {kind} {bound:.6g} "
                                 f"fails): {consequence}")
        if not begun:
            return broken, None
        return broken, (f"the reference input at t = {t:.6g} s leaves the bounds the gains are certified for: "
                        + "; ".join(begun) + ". The law tracks the reference as given; reported once until "
                        "the reference is back within the bound")


def trajectory_bounds(trajectory, t_start, t_end, samples=4001):
    """Extremes of v_d, |w_d|, |v_d'|, |w_d'| over ``samples`` times in [t_start, t_end].

    v_d_min is taken where the reference cruises (trajectories.cruising): a reference that stops
    passes through every speed down to 0 on its way, where no v_min > 0 can bound it.
    """
    rows = trajectories.sample_run(trajectory, t_start, t_end, samples)
    speeds = [r[3] for r in rows]
    cruise = [v for v, cruises in zip(speeds, trajectories.cruising(speeds)) if cruises]
    return TrajectoryBounds(max(speeds), min(cruise) if cruise else math.inf, max(abs(r[4]) for r in rows),
                            max(abs(r[5]) for r in rows), max(abs(r[6]) for r in rows), len(cruise) < len(rows))


def conditions(params, t_end, bounds=None, trajectory=None):
    """Every condition with its value, bound and margin, for controller parameters ``params``.

    Returns a list of :data:`Condition`; ``kind`` is '<=' or '>='; ``enforced`` is False for the
    informational rows. ``bounds`` and ``trajectory``, if given, are those of ``params`` (a caller
    that checks many gains for one reference passes them to fit a CSV path once).
    """
    p = resolve(params)
    if p["trajectory.kind"] == "input" and trajectory is None:
        raise ConstraintError("trajectory.kind = 'input': condition (25) cannot be certified offline for a reference "
                              "that arrives sample by sample; the controller checks each sample against (25.1)-(25.5) "
                              "and warns once per excursion. To run a scenario's reference through the "
                              "controller's inputs, give it a built-in kind and use `wmr-cosim run --reference fmu`")
    trajectory = trajectory or trajectories.from_parameters(p)
    # a sampled (CSV) trajectory is defined on its samples only; the others for all t
    first, last = getattr(trajectory, "t_start", 0.0), getattr(trajectory, "t_end", math.inf)
    b = bounds or trajectory_bounds(trajectory, max(0.0, first), min(t_end, last))
    beta1, beta2 = filter_rates(p)
    s1, s2, s3 = filter_sigmas(p["gain.k1"], p["gain.k2"], p["gain.k3"], beta1, beta2)
    a_v_drive, a_w_drive = physical_accelerations(p)
    values = condition_values(b, s1, s2, s3, beta1, beta2)
    return [
        *(Condition(label, expression + (STOPS_NOTE if label == "(25.2)" and b.stops else ""), value, p[limit], kind,
                    True) for (label, expression, kind, limit, _), value in zip(REFERENCE_CONDITIONS, values)),
        Condition("start", "reference defined from t = 0 s", first, 0.0, "<=", True),
        Condition("stop", "reference defined until the stop time", last, t_end, ">=", True),
        Condition("drive v", "a_v <= A_v = 2 tau_max / (r m), the physical limit", p["limit.a_v"], a_v_drive,
                  "<=", False),
        Condition("drive w", "a_w <= A_w = 2 b tau_max / (r I), the physical limit", p["limit.a_w"], a_w_drive,
                  "<=", False),
        Condition("drive shared", "a_v / A_v + a_w / A_w <= 1, the physical limit (one torque budget)",
                  p["limit.a_v"] / a_v_drive + p["limit.a_w"] / a_w_drive, 1.0, "<=", False),
    ]


def physical_accelerations(params):
    """(A_v, A_w): the largest |v'| and |w'| the torque limit allows with the nominal m, I, r, b.

    Each wheel gives at most tau_max, so (5) gives v' = (tau_R + tau_L)/(r m) and
    w' = b (tau_R - tau_L)/(r I): |v'|/A_v + |w'|/A_w <= 1 (friction and disturbance only take from it).
    """
    p = resolve(params)
    tau, r = p["limit.tau_max"], p["model.wheel_radius"]
    return 2.0 * tau / (r * p["model.mass"]), 2.0 * p["model.half_track"] * tau / (r * p["model.inertia"])


def margin(condition):
    """Positive when the condition holds: bound - value for '<=', value - bound for '>='."""
    c = condition
    return c.bound - c.value if c.kind == "<=" else c.value - c.bound


def enforce(params, t_end, override=False, physics_warnings=True):
    """Raise :class:`ConstraintError` naming the first violated condition of (25), unless ``override``.

    With ``override`` every violation is logged as a warning instead. An informational row that fails
    (a virtual acceleration limit above the physical one) is a warning, or with ``physics_warnings=False``
    a debug message (a sweep would repeat it for every case). Returns the conditions.
    """
    rows = conditions(params, t_end)
    for c in rows:
        if margin(c) >= 0:
            continue
        message = (f"condition {c.label} {c.expression} is violated: {c.value:.6g} {c.kind} {c.bound:.6g} "
                   f"fails by {-margin(c):.3g}")
        if not c.enforced:
            level = logging.WARNING if physics_warnings else logging.DEBUG
            log.log(level, "%s: the virtual acceleration limit exceeds what the torque limit allows, so the "
                    "velocity loop will saturate (the torque limit, not the law, bounds the acceleration)", message)
        elif override:
            log.warning("%s; running anyway because the override was given", message)
        else:
            raise ConstraintError(message + "; `wmr-cosim tune --scenario NAME|FILE` chooses gains that meet (25) "
                                  "for this trajectory and these limits (sigma1 = 1/(2 k2 beta1), sigma2 = "
                                  "k1/(4 k3 beta2), sigma3 = 4/k1; beta = 1 for the paper's law), or change the "
                                  "limits, or pass the override to run anyway")
    return rows


def format_table(rows):
    """The conditions as a Markdown table."""
    lines = ["| condition | expression | value | bound | margin | holds |", "|---|---|---|---|---|---|"]
    for c in rows:
        holds = "yes" if margin(c) >= 0 else ("NO" if c.enforced else "no (informational)")
        lines.append(f"| {c.label} | {c.expression} | {c.value:.4g} | {c.bound:.4g} | {margin(c):.4g} | {holds} |")
    return "\n".join(lines)
