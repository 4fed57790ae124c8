"""Controller parameters: the one table of names, units, defaults and bounds.

The names are the FMU variable names of the controller FMU and the keys of the
``[controller]`` table of a scenario file (``damped.k1`` is ``[controller.damped] k1``).
Bounds are inclusive; ``strict`` makes the lower bound exclusive. A string default marks
a string parameter, a bool default a switch. Why each default is what it is:
docs/derivation.md.
"""

from collections import namedtuple
from math import inf, isfinite, nan
from numbers import Real

Parameter = namedtuple("Parameter", "name default unit low high description strict", defaults=(False,))

LAWS = ("damped", "paper", "baseline")
TRAJECTORIES = ("circle", "figure-eight", "line", "csv", "input")
# what the auxiliary system (35) takes as the torque the actuators applied
APPLIED_TORQUE = ("model", "input")
# what an FMI call that completes with a warning returns, in the order of FMI's statuses (fmi2OK = 0, ...)
WARNING_STATUSES = ("ok", "warning", "discard")
# the velocity gains that the damped law's damped.velocity_rate replaces (velocity_gains)
PLACED_BY_RATE = " (the paper's law; the damped law places it at damped.velocity_rate unless that is 0)"

PARAMETERS = (
    Parameter("law", "damped", "", None, None,
              "control law: 'damped' (the paper's with pole-placed filter rates and hysteresis heading), "
              "'paper' (ISMC, observer, auxiliary system as printed, unit filter rates) or 'baseline' (Kanayama)"),
    # reference trajectory
    Parameter("trajectory.kind", "circle", "", None, None,
              "reference: circle, figure-eight, line, csv, or input (the desired.* inputs, from the host's planner)"),
    Parameter("trajectory.x0", 0.0, "m", -inf, inf, "centre of the circle or figure-eight, start of the line"),
    Parameter("trajectory.y0", 0.0, "m", -inf, inf, "centre of the circle or figure-eight, start of the line"),
    Parameter("trajectory.radius", 2.0, "m", 0.0, inf, "circle radius, half-width of the figure-eight", True),
    Parameter("trajectory.rate", 0.3, "rad/s", -inf, inf, "angular rate of the circle or figure-eight parameter"),
    Parameter("trajectory.phase", 0.0, "rad", -inf, inf, "start angle of the circle or figure-eight parameter"),
    Parameter("trajectory.heading", 0.0, "rad", -inf, inf, "direction of the line"),
    Parameter("trajectory.speed", 0.6, "m/s", 0.0, inf, "speed along the line", True),
    Parameter("trajectory.file", "", "", None, None, "CSV file of t, x, y samples (trajectory.kind = csv)"),
    Parameter("trajectory.fit_time_scale", 2.0, "s", 0.0, inf,
              "knot spacing of the least-squares quintic fit of a CSV path: features faster than this are smoothed", True),
    Parameter("trajectory.stop_radius", 0.001, "m", 0.0, inf,
              "a CSV path stops where its samples stay this close for 0.5 s (about 5 times the noise of samples "
              "logged at rest)"),
    # kinematic law (13)-(14), sigma_1..3 from (19): each ISMC law has its own gains and a run uses only those
    # of its law (docs/derivation.md, "Gains belong to a law"). The damped law's defaults are the closed-form
    # choice (controller/gains.py) for the default reference, the paper's law's the paper's gains
    Parameter("damped.k1", 3.06, "1", 0.0, inf, "damped law: Lyapunov weight of the heading term; sigma3 = 4/k1", True),
    Parameter("damped.k2", 0.578, "s2/m2", 0.0, inf, "damped law: Lyapunov weight of phi1; sigma1 = 1/(2 k2 beta1)",
              True),
    Parameter("damped.k3", 0.102, "s2/rad2", 0.0, inf, "damped law: Lyapunov weight of phi2; sigma2 = k1/(4 k3 beta2)",
              True),
    Parameter("damped.beta1", 2.28, "1/s", 0.0, inf, "damped law: rate of the filter phi1 (14) (the paper's law: 1)",
              True),
    Parameter("damped.beta2", 3.57, "1/s", 0.0, inf, "damped law: rate of the filter phi2 (14) (the paper's law: 1)",
              True),
    Parameter("paper.k1", 0.9, "1", 0.0, inf, "paper's law: Lyapunov weight of the heading term; sigma3 = 4/k1 "
              "(the paper's value)", True),
    Parameter("paper.k2", 5.0 / 3.0, "s2/m2", 0.0, inf, "paper's law: Lyapunov weight of phi1; sigma1 = 1/(2 k2) (the "
              "paper prints 0.2, which breaks its own speed limit: docs/derivation.md section 2)", True),
    Parameter("paper.k3", 1.4, "s2/rad2", 0.0, inf, "paper's law: Lyapunov weight of phi2; sigma2 = k1/(4 k3) "
              "(the paper's value)", True),
    Parameter("heading.hysteresis", 0.5, "rad", 0.0, 3.0,
              "damped law: the heading error may pass +-pi by this much before it jumps to the other side"),
    Parameter("heading.bumpless_rate", 2.0, "1/s", 0.0, inf,
              "damped law: decay rate of the offset that keeps the angular command continuous at a jump", True),
    Parameter("start.join_max", 20.0, "s", 0.0, 60.0,
              "damped law: from its first pose and speeds the law first tracks a join planned in time to the path "
              "(it may reverse), the shortest found within the actuators' limits and at most this long (0: off)"),
    Parameter("start.lead_max", 4.0, "s", 0.0, 20.0,
              "damped law: where the robot starts facing against a reference that comes towards it, the law tracks "
              "the path read ahead by up to this time, merging with it by max(3 lead, 3 s), where no join is planned "
              "(0: off)"),
    # the damped law's velocity loop and the speeds it uses (docs/derivation.md section 17)
    Parameter("damped.velocity_rate", 8.0, "1/s", 0.0, 100.0,
              "damped law: each velocity channel's three poles (sliding surface, reaching law, observer) at -rate: "
              "c = rate, lambda2 = lambda1 k = rate, observer gain rate^2; slow enough for a 50 ms actuator lag "
              "(0: gain.* and observer.gain_* as the paper's law)"),
    Parameter("speed_estimate.bandwidth", 40.0, "rad/s", 0.0, 1000.0,
              "damped law: the measured speeds tracked by an observer with its three poles at this rate, driven by "
              "the law's model of its own command, so that encoder quantisation and noise do not reach the torque "
              "(0: the measured speeds as they are)"),
    Parameter("speed_estimate.calibration_time", 5.0, "s", 0.0, 1000.0,
              "damped law: the scale of the measured speeds is calibrated against the pose over about this time, "
              "so that a wheel radius or track other than the one the encoders assume leaves no tracking error "
              "(0: no calibration)"),
    # the tracking monitor of every law (controller/monitor.py)
    Parameter("monitor.lost_distance", 0.05, "m", 0.0, inf,
              "after the robot came within 1 cm of the path, this far from it is a warning that it is lost", True),
    Parameter("monitor.converge_time", 20.0, "s", 0.0, inf,
              "not within 1 cm of the path this long after the start (and its planned join) is a warning", True),
    # integral sliding mode (26)-(28), corrected; the damped law places them (velocity_gains)
    Parameter("gain.c_v", 7.0, "1/s", 0.0, inf,
              "integral weight c1 of the linear-velocity sliding surface" + PLACED_BY_RATE, True),
    Parameter("gain.c_w", 7.0, "1/s", 0.0, inf,
              "integral weight c2 of the angular-velocity sliding surface" + PLACED_BY_RATE, True),
    Parameter("gain.lambda1", 0.5, "1/s2", 0.0, inf, "amplitude of the tanh reaching term (m/s2 and rad/s2)"),
    Parameter("gain.lambda2", 20.0, "1/s", 0.0, inf, "linear reaching gain" + PLACED_BY_RATE, True),
    Parameter("gain.k_tanh", 20.0, "1/s", 0.0, inf, "slope k of tanh(k s)" + PLACED_BY_RATE, True),
    # disturbance observer (33), corrected
    Parameter("observer.gain_v", 1000.0, "1/s2", 0.0, inf,
              "observer gain of the linear channel (L_v)" + PLACED_BY_RATE, True),
    Parameter("observer.gain_w", 1000.0, "1/s2", 0.0, inf,
              "observer gain of the angular channel (L_w)" + PLACED_BY_RATE, True),
    Parameter("observer.limit", 0.35, "N.m", 0.0, inf,
              "damped law: the estimate is kept within +-limit at each wheel (half the torque limit): one that the "
              "actuators cannot cancel is a transient wound into it, not a disturbance", True),
    # auxiliary anti-saturation system (35)-(36), corrected
    Parameter("aux.k_eps", 5.0, "1/s", 0.0, inf, "decay rate K_eps of the auxiliary state", True),
    Parameter("aux.k_s", 45.0, "1/s", 0.0, inf, "feedback gain K_s of the auxiliary state into the law"),
    Parameter("aux.applied_torque", "model", "", None, None,
              "the applied torque of (35): 'model' (the last command saturated at limit.tau_max: no torque feedback "
              "needed) or 'input' (the tau_applied.* inputs, measured by the plant)"),
    # baseline: Kanayama kinematic law and computed-torque velocity loop
    Parameter("baseline.k_x", 1.0, "1/s", 0.0, inf, "Kanayama longitudinal gain", True),
    Parameter("baseline.k_y", 1.0, "1/m2", 0.0, inf, "Kanayama lateral gain", True),
    Parameter("baseline.k_theta", 2.0, "1/m", 0.0, inf, "Kanayama heading gain", True),
    Parameter("baseline.k_p", 7.0, "1/s", 0.0, inf, "computed-torque velocity gain", True),
    # nominal model of the robot used by the law (5)
    Parameter("model.mass", 10.0, "kg", 0.0, inf, "nominal mass", True),
    Parameter("model.inertia", 7.884, "kg.m2", 0.0, inf, "nominal yaw moment of inertia", True),
    Parameter("model.wheel_radius", 0.05, "m", 0.0, inf, "nominal wheel radius r", True),
    Parameter("model.half_track", 0.15, "m", 0.0, inf, "nominal half track b", True),
    Parameter("model.wheel_friction", 0.0, "N.m.s/rad", 0.0, inf, "nominal viscous wheel friction"),
    # limits: torque for anti-windup, the rest for the checks of (25)
    Parameter("limit.tau_max", 0.7, "N.m", 0.0, inf, "wheel-torque limit the law is designed for", True),
    Parameter("limit.v_min", 0.1, "m/s", 0.0, inf, "lower bound of the virtual linear velocity", True),
    Parameter("limit.v_max", 1.0, "m/s", 0.0, inf, "upper bound of the virtual linear velocity", True),
    Parameter("limit.speed_rate", 4.0, "1/s", 0.0, inf,
              "damped law: v' <= rate (v_max - v) is the most the law commands, so |v| stays below v_max", True),
    Parameter("limit.speed_band", 0.25, "m/s", 0.0, inf,
              "damped law: over [v_max - band, v_max] a command above tau_max is blended into one that keeps its "
              "linear part before turning", True),
    Parameter("limit.w_max", 3.5, "rad/s", 0.0, inf, "bound of the virtual angular velocity", True),
    Parameter("limit.a_v", 2.0, "m/s2", 0.0, inf, "bound of the virtual linear acceleration (25.4)", True),
    Parameter("limit.a_w", 30.0, "rad/s2", 0.0, inf,
              "bound of the virtual angular acceleration (25.5); far above the physical 0.53, see check.py", True),
    # switches for the comparisons
    Parameter("switch.observer", True, "", None, None, "use the disturbance observer"),
    Parameter("switch.aux", True, "", None, None, "use the auxiliary anti-saturation system"),
    Parameter("switch.anti_windup", True, "", None, None, "hold the integrators while the command saturates"),
    # the FMU's answer to a host (docs/fmu.md, "A step above the bound in a strict importer")
    Parameter("fmi.warning_status", "ok", "", None, None,
              "status of an FMI call that completes with a warning (the first step longer than step.max, a reference "
              "sample outside (25)): 'ok' (the warning is logged and the call returns fmi2OK: importers such as "
              "fmusim stop at any other status), 'warning' (fmi2Warning) or 'discard' (the step is refused, "
              "fmi2Discard; at initialisation fmi2Error)"),
)

DEFAULTS = {p.name: p.default for p in PARAMETERS}
BY_NAME = {p.name: p for p in PARAMETERS}
CHOICES = {"law": LAWS, "trajectory.kind": TRAJECTORIES, "aux.applied_torque": APPLIED_TORQUE,
           "fmi.warning_status": WARNING_STATUSES}


def check_value(name, value):
    """Return ``value`` converted to the parameter's type, or raise naming the parameter."""
    spec = BY_NAME.get(name)
    if spec is None and name in MOVED:
        raise KeyError(f"controller parameter {name!r} is a gain of a law now: damped.{MOVED[name]} for the damped "
                       f"law (the default) or paper.{MOVED[name]} for the paper's ([controller.damped] or "
                       f"[controller.paper] {MOVED[name]} = ... in a scenario file)")
    if spec is None:
        raise KeyError(f"unknown controller parameter {name!r}; known: {', '.join(sorted(BY_NAME))}")
    if isinstance(spec.default, bool):
        if not isinstance(value, bool) and value not in (0, 1):
            raise ValueError(f"controller switch {name!r} must be true or false, got {value!r}")
        return bool(value)
    if isinstance(spec.default, str):
        value = str(value)
        if name in CHOICES and value not in CHOICES[name]:
            raise ValueError(f"controller parameter {name!r} = {value!r} must be one of {', '.join(CHOICES[name])}")
        return value
    number = float(value) if isinstance(value, Real) and not isinstance(value, bool) else nan  # not text or a switch
    if not (isfinite(number) and (number > spec.low if spec.strict else number >= spec.low) and number <= spec.high):
        bounds = [f"{'>' if spec.strict else '>='} {spec.low:g}"] * isfinite(spec.low)
        bounds += [f"<= {spec.high:g}"] * isfinite(spec.high)
        bound = " ".join(["a finite number", " and ".join(bounds)]).strip()  # as people write it: "> 0", not "<= inf"
        raise ValueError(f"controller parameter {name!r} = {value!r} must be {bound} ({spec.unit})")
    return number


# The gains of each law, in the order of its law's functions; tune and the closed-form choice set these
LAW_GAINS = {
    "damped": ("damped.k1", "damped.k2", "damped.k3", "damped.beta1", "damped.beta2"),
    "paper": ("paper.k1", "paper.k2", "paper.k3"),
    "baseline": ("baseline.k_x", "baseline.k_y", "baseline.k_theta", "baseline.k_p"),
}
KINEMATIC_LAWS = ("damped", "paper")  # the laws of (13)-(14), checked by (25)
# names before the gains belonged to a law: gain.k1 is damped.k1 or paper.k1 now
MOVED = {f"gain.{key}": key for key in ("k1", "k2", "k3", "beta1", "beta2")}


def kinematic_gains(values, law=None):
    """(k1, k2, k3, beta1, beta2) of the kinematic law ``law`` (default ``values['law']``): the damped law's
    gains, or the paper's with its unit filter rates."""
    law = values["law"] if law is None else law
    if law == "damped":
        return tuple(values[name] for name in LAW_GAINS["damped"])
    if law == "paper":
        return values["paper.k1"], values["paper.k2"], values["paper.k3"], 1.0, 1.0
    raise ValueError(f"law {law!r} has no kinematic gains k1-k3 (its gains: {', '.join(LAW_GAINS[law])})")


def velocity_gains(values, law=None):
    """(c_v, c_w, lambda1, lambda2, k_tanh, L_v, L_w): the velocity loop of the ISMC law ``law`` (default
    ``values['law']``). The damped law places each channel's poles at -p, p = damped.velocity_rate:
    c = p, lambda2 = p and lambda1 k = p (a reaching slope 2 p), observer gain L = p^2, so that the channel's
    characteristic polynomial is (s + p)^3; with p = 0, and for the paper's law, gain.* and observer.gain_*."""
    law = values["law"] if law is None else law
    if law not in KINEMATIC_LAWS:
        raise ValueError(f"law {law!r} has no sliding-mode velocity loop")
    rate = values["damped.velocity_rate"] if law == "damped" else 0.0
    lambda1 = values["gain.lambda1"]
    if rate and lambda1:
        return rate, rate, lambda1, rate, rate / lambda1, rate * rate, rate * rate
    if rate:  # no tanh term: the linear reaching term takes the whole slope
        return rate, rate, 0.0, 2.0 * rate, values["gain.k_tanh"], rate * rate, rate * rate
    return (values["gain.c_v"], values["gain.c_w"], lambda1, values["gain.lambda2"], values["gain.k_tanh"],
            values["observer.gain_v"], values["observer.gain_w"])


def resolve(overrides=None):
    """Defaults updated with ``overrides``, each checked; returns a new dict."""
    values = dict(DEFAULTS)
    for name, value in (overrides or {}).items():
        values[name] = check_value(name, value)
    return values
