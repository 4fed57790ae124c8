"""The plant as a state holder: saturates the commanded torque, lags it, integrates with RK4, measures.

A step of length h is cut into n = ceil(h / max_step) equal RK4 substeps, with the commanded torque held
(zero-order hold) and the disturbance evaluated at each stage time, so that the result does not depend on
how the caller chops time beyond the RK4 truncation error. The effects of a real robot act on what it
applies and measures (docs/derivation.md section 1), each off at its default:

- actuator lag, time constant T: the torque a wheel gets is a(s) = tau + (a_0 - tau) exp(-s/T) over the
  step, exact at every RK4 stage time; tau_applied.* is its mean over the step,
  tau + (a_0 - tau) (T/h) (1 - exp(-h/T)), the saturated command itself when T = 0;
- Coulomb friction: the wheels' mode (dynamics.friction_mode) is held over a substep; a wheel whose speed
  changes sign within it stopped there, at the time regula falsi finds (STOP_ITERATIONS RK4 trials), and
  the substep goes on from there with the modes decided anew; a wheel at rest is kept at exactly zero
  speed, so it neither creeps nor chatters;
- the wheel angles are integrated with the state (phi' = omega, the RK4 sums of v and w), and the
  measurement of plant/sensors.py is taken at the end of every step, delayed by ``delay.steps``.
"""

from collections import namedtuple
from math import ceil, cos, exp, expm1, isfinite, sin

from .dynamics import NO_FRICTION, Coefficients, disturbance, friction_mode, rates, saturate
from .parameters import resolve
from .sensors import Sensors, measure

STATE_NAMES = ("x", "y", "theta", "v", "w")
MEASUREMENT = 7  # pose (3), speeds (2), encoder angles (2)
STOP_ITERATIONS = 4  # regula falsi trials that locate a wheel stopping within a substep
MAX_STOPS = 4  # stops located within one substep (two wheels, each may stop again after a reversal)

Signal = namedtuple("Signal", "name unit description")

INPUTS = (
    Signal("tau.right", "N.m", "commanded torque, right wheel"),
    Signal("tau.left", "N.m", "commanded torque, left wheel"),
)

OUTPUTS = (
    Signal("pose.x", "m", "measured x position"),
    Signal("pose.y", "m", "measured y position"),
    Signal("pose.theta", "rad", "measured heading, not wrapped"),
    Signal("velocity.v", "m/s", "measured linear velocity (from the encoders where sensor.counts_per_rev > 0)"),
    Signal("velocity.w", "rad/s", "measured angular velocity (from the encoders where sensor.counts_per_rev > 0)"),
    Signal("tau_applied.right", "N.m",
           "torque applied at the right wheel, mean over the last step (the saturated command without actuator lag)"),
    Signal("tau_applied.left", "N.m",
           "torque applied at the left wheel, mean over the last step (the saturated command without actuator lag)"),
    Signal("disturbance.right", "N.m", "disturbance acting at the right wheel in (5), now"),
    Signal("disturbance.left", "N.m", "disturbance acting at the left wheel in (5), now"),
    Signal("true_pose.x", "m", "true x position"),
    Signal("true_pose.y", "m", "true y position"),
    Signal("true_pose.theta", "rad", "true heading, not wrapped"),
    Signal("true_velocity.v", "m/s", "true linear velocity"),
    Signal("true_velocity.w", "rad/s", "true angular velocity"),
    Signal("encoder.right", "rad", "right wheel angle as the encoder reports it (a multiple of 2 pi / counts_per_rev)"),
    Signal("encoder.left", "rad", "left wheel angle as the encoder reports it (a multiple of 2 pi / counts_per_rev)"),
)


def lagged(a0, tau, elapsed, time_constant):
    """The lag's torque ``elapsed`` after it was ``a0``, heading to ``tau``."""
    return tau + (a0 - tau) * exp(-elapsed / time_constant) if time_constant else tau


def stage_torques(a0, tau, dt, time_constant):
    """((right, left) at the start, middle and end of a substep of length ``dt``): the RK4 stages' torques."""
    if not time_constant:
        return tau, tau, tau
    half = 0.5 * dt
    return (a0, tuple(lagged(a, t, half, time_constant) for a, t in zip(a0, tau)),
            tuple(lagged(a, t, dt, time_constant) for a, t in zip(a0, tau)))


def rk4(t, dt, state, torques, mode, c):
    """Classical RK4 on (x, y, theta, v, w) over [t, t + dt]: the end state and the increments (ds, dtheta)
    of the arc length and the heading, which the wheel angles follow.

    theta' = w, so the heading stages are the w stages, and the two middle stages share the time
    trigonometry."""
    x, y, th, v, w = state
    (r1, l1), (rm, lm), (r4, l4) = torques
    half = 0.5 * dt
    cos_mid, sin_mid = cos(t + half), sin(t + half)
    dx1, dy1, dv1, dw1 = rates(cos(t), sin(t), cos(th), sin(th), v, w, r1, l1, c, mode)
    v2, w2 = v + half * dv1, w + half * dw1
    th2 = th + half * w
    dx2, dy2, dv2, dw2 = rates(cos_mid, sin_mid, cos(th2), sin(th2), v2, w2, rm, lm, c, mode)
    v3, w3 = v + half * dv2, w + half * dw2
    th3 = th + half * w2
    dx3, dy3, dv3, dw3 = rates(cos_mid, sin_mid, cos(th3), sin(th3), v3, w3, rm, lm, c, mode)
    v4, w4 = v + dt * dv3, w + dt * dw3
    th4 = th + dt * w3
    dx4, dy4, dv4, dw4 = rates(cos(t + dt), sin(t + dt), cos(th4), sin(th4), v4, w4, r4, l4, c, mode)
    s = dt / 6.0
    ds = s * (v + 2.0 * (v2 + v3) + v4)
    dth = s * (w + 2.0 * (w2 + w3) + w4)
    return ((x + s * (dx1 + 2.0 * (dx2 + dx3) + dx4), y + s * (dy1 + 2.0 * (dy2 + dy3) + dy4), th + dth,
             v + s * (dv1 + 2.0 * (dv2 + dv3) + dv4), w + s * (dw1 + 2.0 * (dw2 + dw3) + dw4)), ds, dth)


def hold(state, held_r, held_l, b):
    """``state`` with the wheels at rest at exactly zero speed (v + b w = 0 for the right, v - b w = 0 for the left)."""
    x, y, th, v, w = state
    if held_r and held_l:
        return x, y, th, 0.0, 0.0
    if held_r:
        return x, y, th, -(b * w), w
    if held_l:
        return x, y, th, b * w, w
    return state


def wheel_speed(state, wheel, b):
    """v + b w (right, wheel 0) or v - b w (left): the wheel's speed times r."""
    return state[3] + b * state[4] if wheel == 0 else state[3] - b * state[4]


class Robot:
    """Differential-drive robot with saturated wheel torques, and the effects of a real one.

    Parameters
    ----------
    params : dict, optional
        Overrides of :data:`plant.parameters.DEFAULTS`, checked on construction.
    """

    def __init__(self, params=None):
        self.params = resolve(params)
        self.coefficients = Coefficients(self.params)
        self.sensors = Sensors(self.params)
        self.tau_max = self.params["limit.tau_max"]
        self.max_step = self.params["solver.max_step"]
        self.time_constant = self.params["actuator.time_constant"]
        self.inv_r = 1.0 / self.params["robot.wheel_radius"]
        self.reset()

    def reset(self, time=0.0):
        p = self.params
        self.time = time
        self.state = (p["initial.x"], p["initial.y"], p["initial.theta"], p["initial.v"], p["initial.w"])
        self.tau_applied = (0.0, 0.0)
        self.actuator = (0.0, 0.0)  # the lag's torque now
        self.wheel_angles = (0.0, 0.0)  # from where the encoders started
        measurement, self.counts, self.rng = measure(self.sensors, self.state, self.wheel_angles, (0.0, 0.0), None,
                                                     p["noise.seed"])
        # before the first steps the delayed outputs read as the initial measurement
        self.delay_line = [measurement] * (self.sensors.delay + 1)
        self.head = 0

    @property
    def measurement(self):
        """What the robot measures now: (x, y, theta, v, w, encoder_R, encoder_L), ``delay.steps`` old."""
        return self.delay_line[(self.head + 1) % len(self.delay_line)]

    def measured(self):
        """The controller's inputs: measured pose and velocities, and the applied torque."""
        return self.measurement[:5] + self.tau_applied

    def get_state(self):
        """Everything the next step depends on, as plain values (tuples, floats, ints)."""
        return (self.time, self.state, self.tau_applied, self.actuator, self.wheel_angles, self.counts, self.rng,
                tuple(self.delay_line), self.head)

    def set_state(self, state):
        """Restore a tuple from :meth:`get_state`."""
        time, x, tau, actuator, angles, counts, rng, line, head = state
        if (len(x) != len(STATE_NAMES) or len(tau) != 2 or len(actuator) != 2 or len(angles) != 2 or len(counts) != 2
                or len(line) != self.sensors.delay + 1 or any(len(m) != MEASUREMENT for m in line)
                or not 0 <= head < len(line) or not 0 <= rng < 1 << 64):
            raise ValueError(f"plant state must be (time, 5 state values, 2 applied torques, 2 lagged torques, 2 wheel "
                             f"angles, 2 counts, the noise generator's state, {self.sensors.delay + 1} measurements "
                             f"of {MEASUREMENT} values, the newest one's index)")
        self.time, self.state, self.tau_applied = float(time), tuple(x), tuple(tau)
        self.actuator, self.wheel_angles, self.counts = tuple(actuator), tuple(angles), tuple(counts)
        self.rng, self.delay_line, self.head = int(rng), [tuple(m) for m in line], int(head)

    def outputs(self, disturbance=None):
        """Values of OUTPUTS, in order; ``disturbance`` in place of the computed one if given (what is kept of
        the outputs between steps, where the disturbance is computed when it is read)."""
        m = self.measurement
        return m[:5] + self.tau_applied + (disturbance or self.disturbance()) + self.state + m[5:]

    def disturbance(self):
        """The disturbance (right, left) in N.m acting in (5) at the current time and state."""
        return disturbance(self.time, self.state[2], self.coefficients)

    def step(self, t, h, tau_commanded_r, tau_commanded_l):
        """Apply the saturated torques over [t, t + h] and advance the state to t + h.

        The caller owns the clock (t = t0 + k h, not a running sum), as in fmi2DoStep.
        """
        if not h > 0.0 or not isfinite(h):
            raise ValueError(f"plant step must be positive and finite, got h = {h!r}")
        tau = (saturate(tau_commanded_r, self.tau_max), saturate(tau_commanded_l, self.tau_max))
        if not (isfinite(tau[0]) and isfinite(tau[1])):
            raise ValueError(f"commanded torque must be finite, got ({tau_commanded_r!r}, {tau_commanded_l!r})")
        n = max(1, ceil(h / self.max_step - 1e-9))
        dt = h / n
        T = self.time_constant
        state, angles = self.state, self.wheel_angles
        start = actuator = self.actuator if T else tau  # without lag the torque is the command from the start
        for i in range(n):
            state, actuator, angles = self._substep(t + i * dt, dt, state, actuator, tau, angles)
        self.time = t + h
        self.state, self.actuator, self.wheel_angles = state, actuator, angles
        self.tau_applied = tau if not T else tuple(c + (a0 - c) * (T / h) * -expm1(-h / T)
                                                   for a0, c in zip(start, tau))
        measurement, self.counts, self.rng = measure(self.sensors, state, angles, self.counts, h, self.rng)
        self.head = (self.head + 1) % len(self.delay_line)
        self.delay_line[self.head] = measurement

    def _substep(self, t, dt, state, a0, tau, angles):
        """One RK4 substep from the lag's torque ``a0``; with Coulomb friction, cut where a wheel stops.
        Returns (state, lag torque, wheel angles) at t + dt."""
        c, T = self.coefficients, self.time_constant
        if not c.coulomb:
            torques = stage_torques(a0, tau, dt, T)
            state, ds, dth = rk4(t, dt, state, torques, NO_FRICTION, c)
            return state, torques[2], self._turned(angles, ds, dth, (1.0, 1.0))
        stops = 0
        while True:
            torques = stage_torques(a0, tau, dt, T)
            _, _, th, v, w = state
            mode = friction_mode(cos(t), sin(t), cos(th), sin(th), v, w, *torques[0], c)
            end, ds, dth = rk4(t, dt, state, torques, mode, c)
            # a wheel that turned at the start and not the same way at the end stopped within the substep
            stopping = [i for i in (0, 1) if wheel_speed(state, i, c.b) * mode[i] > 0.0
                        and not wheel_speed(end, i, c.b) * mode[i] > 0.0]
            if not stopping or stops == MAX_STOPS:
                return hold(end, not mode[0], not mode[1], c.b), torques[2], self._turned(angles, ds, dth, mode)
            # the first to stop, by the straight line through its speeds at the start and the end
            wheel = min(stopping, key=lambda i: wheel_speed(state, i, c.b) / (wheel_speed(state, i, c.b)
                                                                              - wheel_speed(end, i, c.b)))
            elapsed, end, ds, dth = self._stop(t, dt, state, a0, tau, mode, wheel, end)
            angles = self._turned(angles, ds, dth, mode)
            state = hold(end, not mode[0] or wheel == 0, not mode[1] or wheel == 1, c.b)
            a0 = tuple(lagged(a, u, elapsed, T) for a, u in zip(a0, tau))
            t, dt, stops = t + elapsed, dt - elapsed, stops + 1

    def _stop(self, t, dt, state, a0, tau, mode, wheel, end):
        """(elapsed, state, ds, dtheta) where ``wheel``, turning over the substep's start and reversed at its
        end, stops: regula falsi on its speed, each trial an RK4 from the substep's start."""
        c = self.coefficients
        lo, hi = 0.0, dt
        f_lo, f_hi = wheel_speed(state, wheel, c.b), wheel_speed(end, wheel, c.b)
        for _ in range(STOP_ITERATIONS):
            elapsed = lo + (hi - lo) * (f_lo / (f_lo - f_hi))
            trial, ds, dth = rk4(t, elapsed, state, stage_torques(a0, tau, elapsed, self.time_constant), mode, c)
            f = wheel_speed(trial, wheel, c.b)
            if f * mode[wheel] > 0.0:
                lo, f_lo = elapsed, f
            elif f * mode[wheel] < 0.0:
                hi, f_hi = elapsed, f
            else:
                break
        return elapsed, trial, ds, dth

    def _turned(self, angles, ds, dth, mode):
        """The wheel angles after the arc ``ds`` and turn ``dth`` (phi' = (v +- b w)/r); a wheel held at rest
        over them keeps its angle."""
        b = self.coefficients.b
        return (angles[0] + (ds + b * dth) * self.inv_r if mode[0] else angles[0],
                angles[1] + (ds - b * dth) * self.inv_r if mode[1] else angles[1])
