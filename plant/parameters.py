"""Plant parameters: the one table of names, units, defaults and bounds.

The names are the FMU variable names of the plant FMU and the keys of the
``[plant]`` table of a scenario file (``robot.mass`` is ``[plant.robot] mass``).
Bounds are inclusive; ``strict`` makes the lower bound exclusive.
"""

from collections import namedtuple
from math import inf, isfinite, nan
from numbers import Real

Parameter = namedtuple("Parameter", "name default unit low high description strict", defaults=(False,))

PARAMETERS = (
    Parameter("robot.mass", 10.0, "kg", 0.0, inf, "true mass of the robot", True),
    Parameter("robot.inertia", 7.884, "kg.m2", 0.0, inf, "true yaw moment of inertia about the wheel-axle centre", True),
    Parameter("robot.wheel_radius", 0.05, "m", 0.0, inf, "wheel radius r", True),
    Parameter("robot.half_track", 0.15, "m", 0.0, inf, "half the distance between the wheels b", True),
    Parameter("robot.wheel_friction", 0.0, "N.m.s/rad", 0.0, inf, "viscous friction at each wheel, torque per wheel speed"),
    Parameter("limit.tau_max", 0.7, "N.m", 0.0, inf, "wheel-torque saturation level of (34)", True),
    Parameter("disturbance.torque_scale", 1.0, "1", 0.0, inf,
              "multiplier of the paper's wheel-torque disturbance [0.1 cos t, 0.1 sin t] N.m (0 = off)"),
    Parameter("disturbance.force_scale", 1.0, "1", 0.0, inf,
              "multiplier of the paper's generalized force [0.1 cos t, 0.1, 0.1 sin t] (N, N, N.m) (0 = off)"),
    Parameter("solver.max_step", 0.001, "s", 0.0, 1.0, "largest internal RK4 step", True),
    Parameter("initial.x", 1.5, "m", -inf, inf, "initial x position"),
    Parameter("initial.y", -0.5, "m", -inf, inf, "initial y position"),
    Parameter("initial.theta", 0.0, "rad", -inf, inf, "initial heading"),
    Parameter("initial.v", 0.0, "m/s", -inf, inf, "initial linear velocity"),
    Parameter("initial.w", 0.0, "rad/s", -inf, inf, "initial angular velocity"),
)

DEFAULTS = {p.name: p.default for p in PARAMETERS}
_BY_NAME = {p.name: p for p in PARAMETERS}


def check_value(name, value):
    """Return ``value`` as a float, or raise ValueError naming the parameter and its bounds."""
    spec = _BY_NAME.get(name)
    if spec is None:
        raise KeyError(f"unknown plant parameter {name!r}; known: {', '.join(sorted(_BY_NAME))}")
    number = float(value) if isinstance(value, Real) and not isinstance(value, bool) else nan  # not text or a switch
    if not (isfinite(number) and (number > spec.low if spec.strict else number >= spec.low) and number <= spec.high):
        bounds = [f"{'>' if spec.strict else '>='} {spec.low:g}"] * isfinite(spec.low)
        bounds += [f"<= {spec.high:g}"] * isfinite(spec.high)
        bound = " ".join(["a finite number", " and ".join(bounds)]).strip()  # as people write it: "> 0", not "<= inf"
        raise ValueError(f"plant parameter {name!r} = {value!r} must be {bound} ({spec.unit})")
    return number


def resolve(overrides=None):
    """Defaults updated with ``overrides``, each checked; returns a new dict."""
    values = dict(DEFAULTS)
    for name, value in (overrides or {}).items():
        values[name] = check_value(name, value)
    return values
