"""The sampled controller every law shares: parameters, reference, pose error, the sample clock.

A controller is sampled at t_0, t_1, ... with the measured pose and velocities and the torque
that the actuator applied since the previous sample. At each sample it first advances its
states over [t_{k-1}, t_k] with the signals held from sample k-1 (zero-order hold: exact for
the linear filters, forward Euler for the integrals), then evaluates the law at t_k.

A law is a subclass, one module each: the paper's (controller/paper_law.py), the default damped law
(controller/damped_law.py: the paper's plus named parts) and the baseline (controller/baseline_law.py).
It implements ``_advance`` (its states over the last interval) and ``_law`` (its command at t_k), and
may override the hooks below, which do nothing here: ``_speeds`` (the speeds the law uses, from the
measured ones), ``_start`` (at the first sample), ``_tracked`` (the reference it tracks instead of the path),
``_due`` (when the robot should be on the path) and ``_check_reference`` (a reference input checked).

Every law is watched by the tracking monitor (controller/monitor.py), which warns once per episode when
the robot is lost, does not converge, or its command chatters in saturation; it changes no command.

INPUTS and OUTPUTS list the signals with the FMU variable name, the attribute that holds
the value, unit and description; the FMU and the result files use the same names.
``fmu_src/native/controller/sampled.c`` is the C twin of :class:`SampledController`.
"""

from collections import namedtuple
from math import isfinite, sqrt

from . import trajectories
from .kinematic import tracking_error
from .monitor import LOST, START, monitor_sample
from .nominal_model import NominalModel
from .parameters import resolve
from .step_bound import (Diverged, divergence_limits, divergence_reason, divergence_scale, largest_sample_period,
                         step_warning)

Signal = namedtuple("Signal", "name attribute unit description start", defaults=(0.0,))

INPUTS = (
    Signal("pose.x", "x", "m", "measured x position"),
    Signal("pose.y", "y", "m", "measured y position"),
    Signal("pose.theta", "theta", "rad", "measured heading"),
    Signal("velocity.v", "v", "m/s", "measured linear velocity"),
    Signal("velocity.w", "w", "rad/s", "measured angular velocity"),
    Signal("tau_applied.right", "tau_applied_r", "N.m", "torque the right actuator applied since the last sample"),
    Signal("tau_applied.left", "tau_applied_l", "N.m", "torque the left actuator applied since the last sample"),
    # the reference, read only with trajectory.kind = 'input'
    *(Signal(*signal) for signal in trajectories.SIGNALS),
)
N_MEASURED = 7  # the inputs before the reference: pose, velocities, applied torque

OUTPUTS = (
    Signal("tau.right", "tau_r", "N.m", "commanded torque, right wheel, before saturation"),
    Signal("tau.left", "tau_l", "N.m", "commanded torque, left wheel, before saturation"),
    Signal("reference.x", "xd", "m", "reference x position"),
    Signal("reference.y", "yd", "m", "reference y position"),
    Signal("reference.theta", "thd", "rad", "reference heading, wrapped to (-pi, pi]"),
    Signal("reference.v", "vd", "m/s", "reference linear velocity"),
    Signal("reference.w", "wd", "rad/s", "reference angular velocity"),
    Signal("path.x", "path_x", "m", "x of the path point: reference.x except while the law tracks a planned join or "
           "the start-up lead"),
    Signal("path.y", "path_y", "m", "y of the path point"),
    Signal("path.error", "path_error", "m", "distance from the robot to the path point: what the settle time measures"),
    Signal("virtual.v", "vr", "m/s", "virtual linear velocity of the kinematic law (13)"),
    Signal("virtual.w", "wr", "rad/s", "virtual angular velocity of the kinematic law (13)"),
    Signal("error.x", "xe", "m", "pose error x_e in the robot frame (11)"),
    Signal("error.y", "ye", "m", "pose error y_e in the robot frame (11)"),
    Signal("error.theta", "theta_e", "rad", "heading error theta_e, wrapped to (-pi, pi]"),
    Signal("error.v", "ev", "m/s", "linear velocity error v - v_r"),
    Signal("error.w", "ew", "rad/s", "angular velocity error w - w_r - o (o: bumpless offset)"),
    Signal("heading.continued", "theta_h", "rad", "heading error the law uses: theta_e continued past +-pi by up to "
           "delta (damped law), theta_e (the paper's law)"),
    Signal("bumpless.w", "off_w", "rad/s", "offset o added to w_r after a hysteresis jump, fading (damped law)"),
    Signal("sliding.v", "s_v", "m/s", "sliding variable of the linear channel (26)"),
    Signal("sliding.w", "s_w", "rad/s", "sliding variable of the angular channel (26)"),
    Signal("estimate.right", "tauhat_r", "N.m", "disturbance estimate, right wheel (33)"),
    Signal("estimate.left", "tauhat_l", "N.m", "disturbance estimate, left wheel (33)"),
    Signal("auxiliary.v", "eps_v", "m/s", "auxiliary state of the linear channel (35)"),
    Signal("auxiliary.w", "eps_w", "rad/s", "auxiliary state of the angular channel (35)"),
    Signal("saturated", "saturated", "", "the command exceeds limit.tau_max at a wheel"),
    Signal("lyapunov", "lyapunov", "1", "V of (17)"),
    Signal("step.max", "step_max", "s", "largest communication step (sample period) the gains tolerate under the "
           "torque limit; a longer step is reported once as a warning (docs/derivation.md)"),
    Signal("speed.v", "v_used", "m/s", "linear velocity the law uses: the damped law's estimate, else velocity.v"),
    Signal("speed.w", "w_used", "rad/s", "angular velocity the law uses: the damped law's estimate, else velocity.w"),
    Signal("calibration.v", "kappa_v", "1", "true over measured linear velocity, calibrated against the pose "
           "(damped law; 1 otherwise)", 1.0),
    Signal("calibration.w", "kappa_w", "1", "true over measured angular velocity, calibrated against the pose "
           "(damped law; 1 otherwise)", 1.0),
    Signal("tracking.lost", "lost", "", "the robot left the path after tracking it, or has not converged "
           "monitor.converge_time after it was due to (warned once per episode)"),
    Signal("command.chatter", "chatter", "", "the command changes sign at most samples while it saturates "
           "(warned once per episode)"),
)
BOOLEAN_OUTPUTS = ("saturated", "tracking.lost", "command.chatter")


class SampledController:
    """What every law shares: parameters, reference, pose error, the sample clock."""

    LAW = None  # the value of the parameter 'law' that a subclass runs

    def __init__(self, params=None):
        given = (params or {}).get("law", self.LAW)
        if given != self.LAW:
            raise ValueError(f"{type(self).__name__} runs law = {self.LAW!r}, not {given!r}: make_controller(params) "
                             "builds the law that params['law'] names")
        self.params = p = resolve({**(params or {}), "law": self.LAW})
        # None: the reference comes from the inputs, each sample checked by _check_reference
        self.trajectory = None if p["trajectory.kind"] == "input" else trajectories.from_parameters(p)
        self.model = NominalModel.from_parameters(p)
        self.tau_max = p["limit.tau_max"]
        self.step_bound, self.step_bound_label = largest_sample_period(p)
        self.divergence_scale = divergence_scale(p)
        self.lost_distance, self.converge_time = p["monitor.lost_distance"], p["monitor.converge_time"]
        # the most the torque limit can change the speeds in a second (v, w), which measured speeds that
        # change faster from sample to sample exceed by their noise
        self.speed_change_limits = (self.model.acceleration(self.tau_max, self.tau_max)[0],
                                    self.model.acceleration(self.tau_max, -self.tau_max)[1])
        self.reset()

    # excursions: the conditions of (25) that the last reference input broke (trajectory.kind = 'input');
    # v_div, w_div, tau_div: the divergence limits, set at the first sample from its speeds;
    # step_warned: the step beyond the bound has been reported; t_start: the first sample's time; monitor: the
    # tracking monitor's state (controller/monitor.py); measured_last: the speeds the last sample measured
    STATE = (("t_prev", "excursions") + tuple(signal.attribute for signal in OUTPUTS)
             + ("v_div", "w_div", "tau_div", "step_warned", "t_start", "monitor", "measured_last"))

    def get_state(self):
        """Every value that the next sample depends on, as a tuple of plain Python values."""
        return tuple(getattr(self, name) for name in self.STATE)

    def set_state(self, state):
        """Restore a tuple from :meth:`get_state`."""
        if len(state) != len(self.STATE):
            raise ValueError(f"controller state has {len(self.STATE)} values, got {len(state)}")
        for name, value in zip(self.STATE, state):
            setattr(self, name, tuple(value) if isinstance(value, list) else value)

    def reset(self):
        self.t_prev = None
        self.excursions = 0
        for signal in OUTPUTS:
            setattr(self, signal.attribute, signal.start)
        self.saturated = self.lost = self.chatter = False
        self.t_start = 0.0
        self.monitor = START
        self.measured_last = (0.0, 0.0)
        self.step_max = self.step_bound
        self.v_div = self.w_div = self.tau_div = 0.0
        self.step_warned = False
        # messages for the host about the last sample (it ran, but the host should know why it may
        # not do what was asked); the FMU adapters log and empty it after every sample
        self.warnings = []

    def sample(self, t, x, y, theta, v, w, tau_applied_r=0.0, tau_applied_l=0.0, *reference):
        """Take the sample at time t and update every output.

        ``reference`` is (x_d, y_d, theta_d, v_d, w_d, v_d', w_d'), read with trajectory.kind = 'input' only.
        """
        if not isfinite(x + y + theta + v + w + tau_applied_r + tau_applied_l):  # one test for the common case
            for signal, value in zip(INPUTS, (x, y, theta, v, w, tau_applied_r, tau_applied_l)):
                if not isfinite(value):
                    raise ValueError(f"controller input {signal.name} is {value!r} at t = {t!r}: "
                                     "inputs must be finite")
        dt = None
        if self.t_prev is not None:
            dt = t - self.t_prev
            if not dt > 0.0:
                raise ValueError(f"controller samples must advance in time: t = {t!r} after {self.t_prev!r}")
            if dt > self.step_max and not self.step_warned:
                self.step_warned = True
                self.warnings.append(step_warning(dt, self.step_max, self.step_bound_label))
        if dt is not None:
            speed_change = max(abs(v - self.measured_last[0]) / (self.speed_change_limits[0] * dt),
                               abs(w - self.measured_last[1]) / (self.speed_change_limits[1] * dt))
        self.measured_last = v, w
        v, w = self.v_used, self.w_used = self._speeds(dt, x, y, theta, v, w)
        if dt is not None:
            self._advance(dt, tau_applied_r, tau_applied_l)
        else:
            self.v_div, self.w_div, self.tau_div = divergence_limits(self.divergence_scale, self.model, self.tau_max,
                                                                     v, w)
            self.t_start = t
            self._start(t, x, y, theta, v, w)
        if self.trajectory is None:
            xd, yd, thd, vd, wd, vd_dot, wd_dot = self._reference_input(t, reference)
            path = xd, yd
        else:
            # a reference that stands still keeps the heading it had (trajectories.py): the previous theta_d
            held = None if self.t_prev is None else self.thd
            t_read = trajectories.sample_time(self.trajectory, t, self.t_prev)
            on_path = self.trajectory.sample(t_read, held)
            path = on_path[:2]
            xd, yd, thd, vd, wd, vd_dot, wd_dot = self._tracked(t, t_read, held, on_path)
        xe, ye, theta_e = tracking_error(xd, yd, thd, x, y, theta)
        self.xd, self.yd, self.thd, self.vd, self.wd = xd, yd, thd, vd, wd
        self.path_x, self.path_y = path
        self.path_error = sqrt((x - path[0]) * (x - path[0]) + (y - path[1]) * (y - path[1]))
        self.xe, self.ye, self.theta_e = xe, ye, theta_e
        self.saturated = False  # the law may set it from the command before it reshapes it (damped law)
        tau_last = self.tau_r, self.tau_l
        self._law(xe, ye, theta_e, v, w, vd, wd, vd_dot, wd_dot)
        self.saturated = self.saturated or abs(self.tau_r) > self.tau_max or abs(self.tau_l) > self.tau_max
        self._check_divergence(t, v, w, dt)
        if dt is not None:
            self.monitor, message = monitor_sample(self.monitor, t, dt, self.path_error, (self.tau_r, self.tau_l),
                                                   tau_last, self.saturated, speed_change, self._due(),
                                                   self.step_max, self.lost_distance, self.converge_time,
                                                   self.tau_max)
            self.lost, self.chatter = self.monitor[0] == LOST, self.monitor[5]
            if message is not None:
                self.warnings.append(message)
        self.t_prev = t

    def _advance(self, dt, tau_applied_r, tau_applied_l):
        """The law's states over the interval dt before this sample, with the signals of the last one held."""
        raise NotImplementedError

    def _law(self, xe, ye, theta_e, v, w, vd, wd, vd_dot, wd_dot):
        """The law at this sample: sets tau_r, tau_l and the law's outputs."""
        raise NotImplementedError

    def _speeds(self, dt, x, y, theta, v, w):
        """The speeds the law uses at this sample (dt: the interval since the last one, None at the first): the
        measured ones."""
        return v, w

    def _start(self, t, x, y, theta, v, w):
        """At the first sample, from the robot's pose and speeds: nothing to plan."""

    def _tracked(self, t, t_read, held, on_path):
        """The reference the law tracks at t: the path, read at t_read (``on_path``)."""
        return on_path

    def _due(self):
        """The time from which the robot should be on the path: its start."""
        return self.t_start

    def _check_reference(self, t, vd, wd, vd_dot, wd_dot):
        """A message about a reference input that leaves what the law is certified for, or None: no check."""
        return None

    def _check_divergence(self, t, v, w, dt):
        """Raise :class:`Diverged` when the speeds or the command leave the limits of divergence_limits."""
        tau = max(abs(self.tau_r), abs(self.tau_l))
        if abs(v) <= self.v_div and abs(w) <= self.w_div and tau <= self.tau_div:  # NaN fails too
            return
        if not abs(v) <= self.v_div:
            what, value, limit = "|velocity.v| (m/s)", abs(v), self.v_div
        elif not abs(w) <= self.w_div:
            what, value, limit = "|velocity.w| (rad/s)", abs(w), self.w_div
        else:
            what, value, limit = "commanded |tau| (N.m)", tau, self.tau_div
        raise Diverged(divergence_reason(t, what, value, limit, dt, self.step_max))

    def _reference_input(self, t, reference):
        """The reference inputs of the sample at t, checked: finite, v_d >= 0, and by :meth:`_check_reference`."""
        if len(reference) != len(trajectories.SIGNALS):
            raise ValueError(f"trajectory.kind = 'input' needs the {len(trajectories.SIGNALS)} reference inputs "
                             f"at t = {t!r}, got {len(reference)}")
        for signal, value in zip(INPUTS[N_MEASURED:], reference):
            if not isfinite(value):
                raise ValueError(f"controller input {signal.name} is {value!r} at t = {t!r}: inputs must be finite")
        vd = reference[3]
        if vd < 0.0:
            not_set = (" (its start value: are the desired.* inputs connected, and set before "
                       "fmi2ExitInitializationMode?)" if vd == trajectories.NOT_SET_SPEED else "")
            raise ValueError(f"controller input desired.v = {vd!r} m/s at t = {t!r}{not_set}: the reference speed "
                             "must be >= 0 (the law tracks forward motion; reverse the path's heading instead)")
        message = self._check_reference(t, vd, *reference[4:])
        if message is not None:
            self.warnings.append(message)
        return reference
