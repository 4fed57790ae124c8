"""Plant parameters: the one table of names, units, defaults and bounds.

The names are the FMU variable names of the plant FMU and the keys of the
``[plant]`` table of a scenario file (``robot.mass`` is ``[plant.robot] mass``).
Bounds are inclusive; ``strict`` makes the lower bound exclusive. An int default marks a whole-number
parameter (an Integer variable of the FMU).

The effects of a real robot on what the plant measures and applies (encoders, the geometry the
encoders assume, measurement noise and delay, actuator lag, Coulomb friction) are off at their
defaults, so that the plant is then the ideal one of the paper, bit for bit: docs/derivation.md
section 1 has their equations.
"""

from collections import namedtuple
from math import inf, isfinite, nan
from numbers import Real

Parameter = namedtuple("Parameter", "name default unit low high description strict", defaults=(False,))

# the largest measurement delay in communication steps: the plant keeps that many past measurements
MAX_DELAY_STEPS = 50

PARAMETERS = (
    Parameter("robot.mass", 10.0, "kg", 0.0, inf, "true mass of the robot", True),
    Parameter("robot.inertia", 7.884, "kg.m2", 0.0, inf, "true yaw moment of inertia about the wheel-axle centre", True),
    Parameter("robot.wheel_radius", 0.05, "m", 0.0, inf, "wheel radius r", True),
    Parameter("robot.half_track", 0.15, "m", 0.0, inf, "half the distance between the wheels b", True),
    Parameter("robot.wheel_friction", 0.0, "N.m.s/rad", 0.0, inf, "viscous friction at each wheel, torque per wheel speed"),
    Parameter("robot.coulomb_friction", 0.0, "N.m", 0.0, inf,
              "Coulomb friction at each wheel: a turning wheel loses this torque, a wheel at rest stays at rest "
              "while it needs no more to hold it (0 = none)"),
    Parameter("limit.tau_max", 0.7, "N.m", 0.0, inf, "wheel-torque saturation level of (34)", True),
    Parameter("actuator.time_constant", 0.0, "s", 0.0, inf,
              "first-order lag of each wheel's torque behind the saturated command, as a motor driver has (0 = none)"),
    Parameter("disturbance.torque_scale", 1.0, "1", 0.0, inf,
              "multiplier of the paper's wheel-torque disturbance [0.1 cos t, 0.1 sin t] N.m (0 = off)"),
    Parameter("disturbance.force_scale", 1.0, "1", 0.0, inf,
              "multiplier of the paper's generalized force [0.1 cos t, 0.1, 0.1 sin t] (N, N, N.m) (0 = off)"),
    Parameter("sensor.counts_per_rev", 0, "1", 0, 2 ** 24,
              "wheel encoders' counts per revolution; velocity.* are then the counts differenced over the last "
              "communication step (0 = ideal: the exact wheel angles and speeds)"),
    Parameter("sensor.wheel_radius", 0.05, "m", 0.0, inf,
              "wheel radius the encoders' speeds assume (robot.wheel_radius is the true one)", True),
    Parameter("sensor.half_track", 0.15, "m", 0.0, inf,
              "half track the encoders' speeds assume (robot.half_track is the true one)", True),
    Parameter("noise.x", 0.0, "m", 0.0, inf, "standard deviation of the Gaussian noise on pose.x, drawn once a step"),
    Parameter("noise.y", 0.0, "m", 0.0, inf, "standard deviation of the Gaussian noise on pose.y, drawn once a step"),
    Parameter("noise.theta", 0.0, "rad", 0.0, inf,
              "standard deviation of the Gaussian noise on pose.theta, drawn once a step"),
    Parameter("noise.v", 0.0, "m/s", 0.0, inf,
              "standard deviation of the Gaussian noise on velocity.v, drawn once a step"),
    Parameter("noise.w", 0.0, "rad/s", 0.0, inf,
              "standard deviation of the Gaussian noise on velocity.w, drawn once a step"),
    Parameter("noise.seed", 1, "1", 0, 2 ** 31 - 1,
              "seed of the noise generator (splitmix64): the same seed gives the same noise in both runtimes"),
    Parameter("delay.steps", 0, "1", 0, MAX_DELAY_STEPS,
              "communication steps by which every measured output (pose, velocity, encoder) lags the truth (0 = none)"),
    Parameter("solver.max_step", 0.001, "s", 0.0, 1.0, "largest internal RK4 step", True),
    Parameter("initial.x", 1.5, "m", -inf, inf, "initial x position"),
    Parameter("initial.y", -0.5, "m", -inf, inf, "initial y position"),
    Parameter("initial.theta", 0.0, "rad", -inf, inf, "initial heading"),
    Parameter("initial.v", 0.0, "m/s", -inf, inf, "initial linear velocity"),
    Parameter("initial.w", 0.0, "rad/s", -inf, inf, "initial angular velocity"),
)

DEFAULTS = {p.name: p.default for p in PARAMETERS}
_BY_NAME = {p.name: p for p in PARAMETERS}


def is_whole_number_parameter(spec):
    """Whether a row takes whole numbers (an int default; bool is not one)."""
    return isinstance(spec.default, int) and not isinstance(spec.default, bool)


def check_value(name, value):
    """Return ``value`` as a float (an int for a whole-number parameter), or raise ValueError naming the
    parameter and its bounds."""
    spec = _BY_NAME.get(name)
    if spec is None:
        raise KeyError(f"unknown plant parameter {name!r}; known: {', '.join(sorted(_BY_NAME))}")
    if is_whole_number_parameter(spec):
        whole = not isinstance(value, bool) and (isinstance(value, int) or (isinstance(value, float)
                                                                            and value.is_integer()))
        if not (whole and spec.low <= value <= spec.high):
            raise ValueError(f"plant parameter {name!r} = {value!r} must be a whole number from {spec.low} to "
                             f"{spec.high} ({spec.unit})")
        return int(value)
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
