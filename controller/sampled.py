"""The discrete-time controllers: state holders that call the laws once per sample.

A controller is sampled at t_0, t_1, ... with the measured pose and velocities and the torque
that the actuator applied since the previous sample. At each sample it first advances its
states over [t_{k-1}, t_k] with the signals held from sample k-1 (zero-order hold: exact for
the linear filters, forward Euler for the integrals), then evaluates the law at t_k.

INPUTS and OUTPUTS list the signals with the FMU variable name, the attribute that holds
the value, unit and description; the FMU and the result files use the same names.
"""

from collections import namedtuple
from math import cos, exp, isfinite, sin, sqrt

from . import join, trajectories
from .check import SampleCheck
from .dynamic import (
    auxiliary_step,
    commanded_acceleration,
    filter_step,
    linear_first,
    observer_rate,
    sliding_variable,
    speed_limited,
    torque_for_acceleration,
)
from .dynamic import saturate
from .hybrid_heading import continued_heading, hysteresis_jump, offset_step
from .kinematic import error_rates, filter_sigmas, kinematic_law_rates, lyapunov, tracking_error
from .nominal_model import NominalModel
from .parameters import KINEMATIC_LAWS, kinematic_gains, resolve
from .step_bound import Diverged, divergence_limits, divergence_reason, largest_sample_period, step_warning
from .trajectories import STOPPED_SPEED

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
    Signal("error.theta", "the", "rad", "heading error theta_e, wrapped to (-pi, pi]"),
    Signal("error.v", "ev", "m/s", "linear velocity error v - v_r"),
    Signal("error.w", "ew", "rad/s", "angular velocity error w - w_r - o (o: bumpless offset)"),
    Signal("heading.hybrid", "th_h", "rad", "heading error the law uses, in [-pi - delta, pi + delta] (damped law)"),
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
)


class SampledController:
    """What both laws share: parameters, reference, pose error, the sample clock."""

    def __init__(self, params=None):
        self.params = p = resolve(params)
        # None: the reference comes from the inputs, each sample checked against (25)
        self.trajectory = None if p["trajectory.kind"] == "input" else trajectories.from_parameters(p)
        # the reference inputs are checked against (25) of the law's gains; the baseline law has no (25)
        self.check_sample = SampleCheck(p) if self.trajectory is None and p["law"] in KINEMATIC_LAWS else None
        self.model = NominalModel.from_parameters(p)
        self.tau_max = p["limit.tau_max"]
        # the planned join and the start-up lead are the damped law's, on a trajectory it reads itself
        own = p["law"] == "damped" and self.trajectory is not None
        self.join_max = p["start.join_max"] if own else 0.0
        self.lead_max = p["start.lead_max"] if own else 0.0
        self.step_bound, self.step_bound_label = largest_sample_period(p)
        self.reset()

    # excursions: the conditions of (25) that the last reference input broke (trajectory.kind = 'input');
    # v_div, w_div, tau_div: the divergence limits, set at the first sample from its speeds;
    # step_warned: the step beyond the bound has been reported; t_start, join, lead: the first sample's time
    # and the join (join.FIELDS, or ()) or start-up lead chosen there
    STATE = (("t_prev", "excursions") + tuple(signal.attribute for signal in OUTPUTS)
             + ("v_div", "w_div", "tau_div", "step_warned", "t_start", "join", "lead"))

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
            setattr(self, signal.attribute, 0.0)
        self.saturated = False
        self.step_max = self.step_bound
        self.v_div = self.w_div = self.tau_div = 0.0
        self.step_warned = False
        self.t_start = self.lead = 0.0
        self.join = ()
        # messages for the host about the last sample (it ran, but the host should know why it may
        # not do what was asked); the FMU adapters log and empty it after every sample
        self.warnings = []

    def sample(self, t, x, y, th, v, w, tau_applied_r=0.0, tau_applied_l=0.0, *reference):
        """Take the sample at time t and update every output.

        ``reference`` is (x_d, y_d, theta_d, v_d, w_d, v_d', w_d'), read with trajectory.kind = 'input' only.
        """
        if not isfinite(x + y + th + v + w + tau_applied_r + tau_applied_l):  # one test for the common case
            for signal, value in zip(INPUTS, (x, y, th, v, w, tau_applied_r, tau_applied_l)):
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
            self._advance(dt, tau_applied_r, tau_applied_l)
        else:
            self.v_div, self.w_div, self.tau_div = divergence_limits(self.params, v, w)
            self.t_start = t
            if self.join_max:
                self.join = join.plan(self.trajectory, t, x, y, th, v, w, self.join_max, self.model, self.tau_max,
                                      self.params["limit.v_max"])
            if self.lead_max and not self.join:
                self.lead = trajectories.start_lead(self.trajectory, t, x, y, th, self.lead_max)
        if self.trajectory is None:
            xd, yd, thd, vd, wd, vd_dot, wd_dot = self._reference_input(t, reference)
            path = xd, yd
        else:
            # a reference that stands still keeps the heading it had (trajectories.py): the previous theta_d
            held = None if self.t_prev is None else self.thd
            t_read = trajectories.sample_time(self.trajectory, t, self.t_prev)
            # the law tracks the path, or at the start a planned join or the path read ahead
            tracked = self.trajectory.sample(t_read, held)
            path = tracked[:2]
            since_start = t - self.t_start
            if since_start < join.duration(self.join):
                tracked = join.sample(self.join, since_start)
            elif self.lead and since_start < trajectories.lead_merge_time(self.lead):
                tracked = trajectories.read_ahead(self.trajectory, t_read, since_start, self.lead, held)
            xd, yd, thd, vd, wd, vd_dot, wd_dot = tracked
        xe, ye, the = tracking_error(xd, yd, thd, x, y, th)
        self.xd, self.yd, self.thd, self.vd, self.wd = xd, yd, thd, vd, wd
        self.path_x, self.path_y = path
        self.path_error = sqrt((x - path[0]) * (x - path[0]) + (y - path[1]) * (y - path[1]))
        self.xe, self.ye, self.the = xe, ye, the
        self.saturated = False  # the law may set it from the command before it reshapes it (damped law)
        self._law(xe, ye, the, v, w, vd, wd, vd_dot, wd_dot)
        self.saturated = self.saturated or abs(self.tau_r) > self.tau_max or abs(self.tau_l) > self.tau_max
        self._check_divergence(t, v, w, dt)
        self.t_prev = t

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
        """The reference inputs of the sample at t, checked: finite, v_d >= 0, and against (25)."""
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
        if self.check_sample is not None:
            self.excursions, message = self.check_sample(t, vd, *reference[4:], self.excursions)
            if message is not None:
                self.warnings.append(message)
        return reference


class ISMCController(SampledController):
    """The paper's controller: kinematic law (13)-(14), ISMC (26)-(28), observer (33), auxiliary system (35)-(36).

    ``law = 'paper'``: as printed (unit filter rates, theta_e wrapped at +-pi). ``law = 'damped'``: filter
    rates beta1, beta2 and the hysteresis heading error with bumpless transfer (controller/hybrid_heading.py).
    """

    STATE = SampledController.STATE + ("phi1", "phi2", "int_v", "int_w", "e0_v", "e0_w", "off_w_dot", "_held")

    def __init__(self, params=None):
        super().__init__(params)
        p = self.params
        self.k1, self.k2, self.k3, self.beta1, self.beta2 = kinematic_gains(p)  # those of its law only
        self.hybrid = p["law"] == "damped"
        self.hysteresis, self.bumpless_rate = p["heading.hysteresis"], p["heading.bumpless_rate"]
        self.v_max, self.speed_rate, self.speed_band = p["limit.v_max"], p["limit.speed_rate"], p["limit.speed_band"]
        self.sigma1, self.sigma2, self.sigma3 = filter_sigmas(self.k1, self.k2, self.k3, self.beta1, self.beta2)
        self.c_v, self.c_w = p["gain.c_v"], p["gain.c_w"]
        self.lambda1, self.lambda2, self.k_tanh = p["gain.lambda1"], p["gain.lambda2"], p["gain.k_tanh"]
        self.gain_v, self.gain_w, self.estimate_limit = p["observer.gain_v"], p["observer.gain_w"], p["observer.limit"]
        self.k_eps, self.k_s = p["aux.k_eps"], p["aux.k_s"]
        self.use_observer, self.use_aux = p["switch.observer"], p["switch.aux"]
        self.applied_from_model = p["aux.applied_torque"] == "model"
        self.anti_windup = p["switch.anti_windup"]
        self._dt = None  # the exponentials of the last sample interval, recomputed when it changes

    def reset(self):
        super().reset()
        self.phi1 = self.phi2 = 0.0
        self.int_v = self.int_w = 0.0
        self.e0_v = self.e0_w = 0.0
        self.off_w_dot = 0.0
        self._held = None  # signals of the last sample, held over the next interval

    def _advance(self, dt, tau_applied_r, tau_applied_l):
        u1, u2 = self._held
        if dt != self._dt:
            self._dt, self._aux_decay = dt, exp(-self.k_eps * dt)
            self._decay1, self._decay2 = exp(-self.beta1 * dt), exp(-self.beta2 * dt)
        self.phi1 = filter_step(self.phi1, u1, self._decay1)
        self.phi2 = filter_step(self.phi2, u2, self._decay2)
        if self.hybrid:
            self.off_w, self.off_w_dot = offset_step(self.off_w, self.off_w_dot, self.bumpless_rate, dt)
        if not (self.anti_windup and self.saturated):
            self.int_v += dt * self.ev
            self.int_w += dt * self.ew
            if self.use_observer:
                rate_r, rate_l = observer_rate(self.s_v, self.s_w, self.gain_v, self.gain_w, self.model)
                self.tauhat_r += dt * rate_r
                self.tauhat_l += dt * rate_l
                if self.hybrid:  # the damped law: a wound-up estimate would hold the command in saturation
                    self.tauhat_r = saturate(self.tauhat_r, self.estimate_limit)
                    self.tauhat_l = saturate(self.tauhat_l, self.estimate_limit)
        if self.use_aux:
            if self.applied_from_model:  # what the actuators applied, if they saturate at limit.tau_max
                tau_applied_r, tau_applied_l = saturate(self.tau_r, self.tau_max), saturate(self.tau_l, self.tau_max)
            self.eps_v, self.eps_w = auxiliary_step(self.eps_v, self.eps_w, tau_applied_r, tau_applied_l,
                                                    self.tau_r, self.tau_l, self.k_eps, self._aux_decay, self.model)

    def _kinematic(self, xe, ye, th_h, v, w, vd, wd, vd_dot, wd_dot):
        return kinematic_law_rates(xe, ye, th_h, v, w, vd, wd, vd_dot, wd_dot, self.phi1, self.phi2,
                                   self.sigma1, self.sigma2, self.sigma3, self.beta1, self.beta2)

    def _law(self, xe, ye, the, v, w, vd, wd, vd_dot, wd_dot):
        th_c = the if (self.t_prev is None or not self.hybrid) else continued_heading(the, self.th_h)
        th_h = hysteresis_jump(th_c, self.hysteresis) if self.hybrid else th_c
        vr, wr, vr_dot, wr_dot, u1, u2 = self._kinematic(xe, ye, th_h, v, w, vd, wd, vd_dot, wd_dot)
        if th_h != th_c:
            # bumpless transfer: the offset takes up the jump of w_r and w_r', so the command stays continuous
            _, wr_c, _, wr_dot_c, _, _ = self._kinematic(xe, ye, th_c, v, w, vd, wd, vd_dot, wd_dot)
            self.off_w += wr_c - wr
            self.off_w_dot += wr_dot_c - wr_dot
        wr_dot += self.off_w_dot
        ev, ew = v - vr, w - (wr + self.off_w)
        if self.t_prev is None:
            self.e0_v, self.e0_w = ev, ew
        s_v = sliding_variable(ev, self.e0_v, self.int_v, self.c_v)
        s_w = sliding_variable(ew, self.e0_w, self.int_w, self.c_w)
        aux_v, aux_w = (self.k_s * self.eps_v, self.k_s * self.eps_w) if self.use_aux else (0.0, 0.0)
        a_v, a_w = commanded_acceleration(ev, ew, s_v, s_w, vr_dot, wr_dot, aux_v, aux_w, self.c_v, self.c_w,
                                          self.lambda1, self.lambda2, self.k_tanh)
        if self.hybrid:
            a_v = speed_limited(a_v, v, self.v_max, self.speed_rate)
        tau_r, tau_l = torque_for_acceleration(a_v, a_w, v, w, self.tauhat_r, self.tauhat_l, self.model)
        self.saturated = abs(tau_r) > self.tau_max or abs(tau_l) > self.tau_max
        if self.hybrid and self.saturated:
            # blended in over the speed band so that the command stays continuous in v, and as the reference
            # comes to rest (|v_d| < STOPPED_SPEED): at a stop holding the place comes before turning
            weight = min(1.0, max(0.0, (abs(v) - self.v_max + self.speed_band) / self.speed_band,
                                  1.0 - abs(vd) / STOPPED_SPEED))
            first_r, first_l = linear_first(tau_r, tau_l, self.tau_max)
            tau_r, tau_l = tau_r + weight * (first_r - tau_r), tau_l + weight * (first_l - tau_l)
        self.tau_r, self.tau_l = tau_r, tau_l
        self.vr, self.wr, self.ev, self.ew, self.s_v, self.s_w = vr, wr, ev, ew, s_v, s_w
        self.th_h = th_h
        self.lyapunov = lyapunov(xe, ye, th_h, self.phi1, self.phi2, self.k1, self.k2, self.k3)
        self._held = (u1, u2)


class KanayamaController(SampledController):
    """Baseline: Kanayama's kinematic law with a computed-torque velocity loop.

        v_r = v_d cos theta_e + k_x x_e,   w_r = w_d + v_d (k_y y_e + k_theta sin theta_e)
        tau_c = Mbar (nu_r' - k_p (nu - nu_r)) + Vbar nu,  nu_r' differentiated along (12)
    """

    def __init__(self, params=None):
        super().__init__(params)
        p = self.params
        self.k_x, self.k_y, self.k_theta = p["baseline.k_x"], p["baseline.k_y"], p["baseline.k_theta"]
        self.k_p = p["baseline.k_p"]

    def _advance(self, dt, tau_applied_r, tau_applied_l):
        pass  # the baseline law is static

    def _law(self, xe, ye, the, v, w, vd, wd, vd_dot, wd_dot):
        dxe, dye, dthe = error_rates(xe, ye, the, v, w, vd, wd)
        c, s = cos(the), sin(the)
        lateral = self.k_y * ye + self.k_theta * s
        vr = vd * c + self.k_x * xe
        wr = wd + vd * lateral
        vr_dot = vd_dot * c - vd * s * dthe + self.k_x * dxe
        wr_dot = wd_dot + vd_dot * lateral + vd * (self.k_y * dye + self.k_theta * c * dthe)
        ev, ew = v - vr, w - wr
        m = self.model
        tau_r, tau_l = m.torque(vr_dot - self.k_p * ev, wr_dot - self.k_p * ew)
        f_r, f_l = m.friction(v, w)
        self.tau_r, self.tau_l = tau_r + f_r, tau_l + f_l
        self.vr, self.wr, self.ev, self.ew = vr, wr, ev, ew


def make_controller(params=None):
    """The controller that ``params['law']`` names."""
    p = resolve(params)
    return {"damped": ISMCController, "paper": ISMCController, "baseline": KanayamaController}[p["law"]](p)
