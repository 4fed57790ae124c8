"""Parameter check: conditions (19) and (25) of the velocity-constrained kinematic law.

Given the limits of Hypothesis 1 (v_min, v_max, w_max, a_v, a_w) and the bounds of a reference
trajectory (8)-(10), the virtual velocities (13) respect the limits if::

    v_d_max + sigma1 <= v_max                                                   (25.1)
    v_d_min - sigma1 >= v_min                                                   (25.2)
    w_d_max + sigma2 + sigma3 v_d_max <= w_max                                  (25.3)
    a_vd_max + 2 beta1 sigma1 <= a_v                                            (25.4)
    a_wd_max + 7 v_d_max + 3 sigma1 + (2 beta2 + 3) sigma2 + 3 sigma3 v_d_max + w_d_max <= a_w   (25.5)

with sigma from (19) for the gains of the law that runs (controller/parameters.py, kinematic_gains),
which makes V' of (17) negative semi-definite; beta1 = beta2 = 1 is the paper's (|phi_i'| <= 2 beta_i
sigma_i is where the rates enter). The baseline law has no sigma and no (25). Positivity of the gains
is enforced by the parameter table. The trajectory bounds are the extremes over samples of the run,
v_d_min where the reference cruises if it stops (docs/derivation.md, "References that stop"); two
rows check that a sampled (CSV) reference covers the run.

Each violated row has a cause and the remedy that fits it (:func:`enforce`): the gains, where other
gains meet the row (its ``path_value``, the row with every sigma = 0, meets it); the limits, where no
gains can (the reference alone needs more than its ``limit`` allows); a reference that starts after
t = 0 or ends before the stop time. The words of the remedies are the library's by default; the tool
passes its own (the command and the user's scenario filled in).

Four rows compare with what the actuators can deliver: the torque limit gives at most
A_v = 2 tau_max / (r m) and A_w = 2 b tau_max / (r I), shared as |v'|/A_v + |w'|/A_w <= 1
(2.8 m/s2 and 0.53 rad/s2 for the nominal robot). That a_v, a_w exceed them is information, said
once per process: (25) bounds the virtual velocities, and where the law asks for more than the torque
gives the actuator saturates (which the anti-windup and the auxiliary system are for). That the
reference itself needs more (``drive reference``) is a warning: no gains can follow it on the path.
"""

import logging
import math
from collections import namedtuple

from . import trajectories
from .kinematic import filter_sigmas
from .parameters import KINEMATIC_LAWS, LAW_GAINS, kinematic_gains, resolve

log = logging.getLogger(__name__)

Condition = namedtuple("Condition", "label expression value bound kind enforced path_value limit",
                       defaults=(None, None))
TrajectoryBounds = namedtuple("TrajectoryBounds", "v_d_max v_d_min w_d_max a_vd_max a_wd_max stops", defaults=(False,))

# How the remedies say what to do; the tool replaces them with its commands and the user's file
# (cosim/config/refusals.py). Keys: tune (gains that meet (25)), override, set (a parameter), stop
# (a shorter run), path (the reference's samples); set may use {name} (limit.v_min), {table}, {key}, {value}.
LIBRARY_WORDS = {
    "tune": "other gains meet it (the closed-form choice of controller/gains.py does, "
            "`wmr-cosim tune` makes them fast)",
    "override": "enforce(..., override=True) runs anyway",
    "set": "set {name} = {value:.3g}",
    "stop": "stop the run at t = {t:.6g} s",
    "path": "the reference's samples",
}
LIMIT_HINTS = {  # (25) row -> (limit, the direction it must move, what the reference would change instead)
    "(25.1)": ("limit.v_max", "above", "slow the path down"),
    "(25.2)": ("limit.v_min", "below", "speed the path up"),
    "(25.3)": ("limit.w_max", "above", "turn less sharply"),
    "(25.4)": ("limit.a_v", "above", "accelerate more gently"),
    "(25.5)": ("limit.a_w", "above", "turn less sharply and more slowly"),
}


class ConstraintError(ValueError):
    """A parameter set that violates a condition of (25), or a reference that does not cover the run.

    ``condition`` is the row, ``cause`` one of 'gains', 'limits', 'start', 'stop'.
    """

    def __init__(self, message, condition=None, cause=None):
        super().__init__(message)
        self.condition, self.cause = condition, cause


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
        k1, k2, k3, *self.rates = kinematic_gains(p)
        self.sigmas = filter_sigmas(k1, k2, k3, *self.rates)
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


def reference_span(trajectory, t_end):
    """(first, last): where a trajectory is defined (a sampled one on its samples, the others for all t)."""
    return getattr(trajectory, "t_start", 0.0), getattr(trajectory, "t_end", math.inf)


def conditions(params, t_end, bounds=None, trajectory=None, law=None):
    """Every condition with its value, bound and margin, for controller parameters ``params``.

    Returns a list of :data:`Condition`; ``kind`` is '<=' or '>='; ``enforced`` is False for the
    informational rows. ``bounds`` and ``trajectory``, if given, are those of ``params`` (a caller
    that checks many gains for one reference passes them to fit a CSV path once). ``law`` (default
    ``params['law']``) chooses whose gains the (25) rows check; the baseline law has no (25) rows.
    """
    p = resolve(params)
    law = p["law"] if law is None else law
    if p["trajectory.kind"] == "input" and trajectory is None:
        raise ConstraintError("trajectory.kind = 'input': condition (25) cannot be certified offline for a reference "
                              "that arrives sample by sample; the controller checks each sample against (25.1)-(25.5) "
                              "and warns once per excursion. To run a scenario's reference through the "
                              "controller's inputs, give it a built-in kind and use `wmr-cosim run --reference fmu`")
    trajectory = trajectory or trajectories.from_parameters(p)
    first, last = reference_span(trajectory, t_end)
    b = bounds or trajectory_bounds(trajectory, max(0.0, first), min(t_end, last))
    a_v_drive, a_w_drive = physical_accelerations(p)
    rows = []
    if law in KINEMATIC_LAWS:
        k1, k2, k3, beta1, beta2 = kinematic_gains(p, law)
        values = condition_values(b, *filter_sigmas(k1, k2, k3, beta1, beta2), beta1, beta2)
        on_path = condition_values(b, 0.0, 0.0, 0.0, beta1, beta2)  # every sigma = 0: what the reference alone needs
        rows += [Condition(label, expression + (STOPS_NOTE if label == "(25.2)" and b.stops else ""), value, p[limit],
                           kind, True, path, limit)
                 for (label, expression, kind, limit, _), value, path in zip(REFERENCE_CONDITIONS, values, on_path)]
    rows += [
        Condition("start", "reference defined from t = 0 s", first, 0.0, "<=", True),
        Condition("stop", "reference defined until the stop time", last, t_end, ">=", True),
        Condition("drive v", "a_v <= A_v = 2 tau_max / (r m), the physical limit", p["limit.a_v"], a_v_drive,
                  "<=", False),
        Condition("drive w", "a_w <= A_w = 2 b tau_max / (r I), the physical limit", p["limit.a_w"], a_w_drive,
                  "<=", False),
        Condition("drive shared", "a_v / A_v + a_w / A_w <= 1, the physical limit (one torque budget)",
                  p["limit.a_v"] / a_v_drive + p["limit.a_w"] / a_w_drive, 1.0, "<=", False),
        Condition("drive reference", "a_vd_max / A_v + a_wd_max / A_w <= 1: the reference within the torque limit",
                  b.a_vd_max / a_v_drive + b.a_wd_max / a_w_drive, 1.0, "<=", False),
    ]
    return rows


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


def cause_of(condition):
    """'gains', 'limits', 'start' or 'stop': why a violated row fails, so that its remedy fits."""
    if condition.label in ("start", "stop"):
        return condition.label
    # the gains' part of a row is positive, so other gains can meet it only if the reference leaves room
    room = condition.path_value < condition.bound if condition.kind == "<=" else condition.path_value > condition.bound
    return "gains" if room else "limits"


def remedy(condition, params, t_end, words=None, bounds=None, trajectory=None):
    """What to do about a violated row, in ``words`` (default :data:`LIBRARY_WORDS`); ``bounds`` and
    ``trajectory`` as for :func:`conditions`."""
    w = {**LIBRARY_WORDS, **(words or {})}
    c, cause = condition, cause_of(condition)
    if cause == "stop":
        return (f"the reference ends at t = {c.value:.6g} s, before the stop time {t_end:.6g} s: shorten the run "
                f"({w['stop'].format(t=c.value)}) or extend {w['path']} to t >= {t_end:.6g} s")
    if cause == "start":
        return (f"the reference starts at t = {c.value:.6g} s: it must be defined from t = 0, so shift the times "
                f"of {w['path']} to start at 0")
    limit, direction, instead = LIMIT_HINTS[c.label]
    if cause == "limits":
        # with the limit at twice the reference's distance from it, gains get as much room as the reference uses
        needed = c.path_value / 2.0 if direction == "below" else max(2.0 * c.path_value, c.path_value + 0.1)
        table, _, key = limit.rpartition(".")
        setting = w["set"].format(name=limit, table=table, key=key, value=needed)
        return (f"no gains can meet it: the reference alone needs {c.path_value:.4g} against {limit} = "
                f"{c.bound:.4g}; {setting} (or any value {direction} {c.path_value:.4g} that leaves room for the "
                f"gains), or {instead}; {w['override']}")
    law = resolve(params)["law"]
    text = (f"the gains of the {law} law ({', '.join(LAW_GAINS[law])}) break it for this reference and these "
            f"limits; {w['tune']}; {w['override']}")
    other = next(o for o in KINEMATIC_LAWS if o != law)
    if _meet_with_rates_of(other, params, t_end, bounds, trajectory):
        text += (f". These k1, k2, k3 meet (25) with the filter rates of the {other} law: if they were written for "
                 f"it, give them as {other}.k1-k3 and run law = '{other}'")
    return text


def _meet_with_rates_of(other, params, t_end, bounds, trajectory):
    """Whether the running law's k1-k3 meet every row of (25) with ``other``'s filter rates."""
    p = resolve(params)
    k1, k2, k3, _, _ = kinematic_gains(p)
    moved = {**p, "law": other, **dict(zip(LAW_GAINS[other], (k1, k2, k3)))}
    return all(margin(c) >= 0 for c in conditions(moved, t_end, bounds, trajectory) if c.label.startswith("(25"))


_TOLD = set()  # the informational messages said in this process (said once, not on every run)


def enforce(params, t_end, override=False, bounds=None, trajectory=None, words=None, quiet=False):
    """Raise :class:`ConstraintError` naming the first violated condition and its remedy.

    With ``override`` a violation of (25) is logged as a warning instead (a reference that does not
    cover the run is refused all the same: the run would fail where it ends). ``words`` are the
    remedies' wording (see :data:`LIBRARY_WORDS`). The informational rows are logged once per process
    (the physical limits, at info level) or as a warning (a reference beyond the torque limit); with
    ``quiet`` (a sweep's cases) nothing is logged above debug. Returns the conditions.
    """
    trajectory = trajectory or trajectories.from_parameters(resolve(params))
    rows = conditions(params, t_end, bounds, trajectory)
    physics = []
    for c in sorted(rows, key=lambda c: c.label not in ("start", "stop")):  # a run the reference cannot cover first
        if margin(c) >= 0:
            continue
        if not c.enforced:
            physics.append(c)
            continue
        violation = (f"condition {c.label} {c.expression} is violated: {c.value:.6g} {c.kind} {c.bound:.6g} "
                     f"fails by {-margin(c):.3g}")
        if override and cause_of(c) in ("gains", "limits"):
            log.warning("%s; running anyway (override)", violation)
        else:
            raise ConstraintError(f"{violation}; {remedy(c, params, t_end, words, bounds, trajectory)}", c,
                                  cause_of(c))
    _tell(physics, resolve(params), quiet)
    return rows


def _tell(failed, p, quiet):
    """Log the failed informational rows: once per process, at info level (or as a warning for the reference)."""
    labels = {c.label: c for c in failed}
    messages = []
    if "drive reference" in labels:
        c = labels["drive reference"]
        messages.append((logging.WARNING,
                         f"the reference itself needs {c.value:.3g} of the torque budget (a_vd_max / A_v + "
                         f"a_wd_max / A_w, 1 is all of it): the robot cannot follow it even on the path; slow it "
                         f"down, or raise limit.tau_max (the plant's and the controller's) to at least "
                         f"{c.value * p['limit.tau_max']:.3g} N m"))
    if {"drive v", "drive w", "drive shared"} & set(labels):
        a_v_drive, a_w_drive = physical_accelerations(p)
        messages.append((logging.INFO,
                         f"(information) the torque will saturate at times, as designed: (25) allows limit.a_v = "
                         f"{p['limit.a_v']:.3g} m/s2, limit.a_w = {p['limit.a_w']:.3g} rad/s2, limit.tau_max = "
                         f"{p['limit.tau_max']:.3g} N m gives {a_v_drive:.3g}, {a_w_drive:.3g} (shared; "
                         "docs/derivation.md section 2)"))
    for level, text in messages:
        if quiet:
            log.debug("%s", text)
        elif text not in _TOLD:
            _TOLD.add(text)
            log.log(level, "%s", text)
