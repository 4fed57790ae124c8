"""The discrete-time controllers: state holders that call the laws once per sample.

A controller is sampled at t_0, t_1, ... with the measured pose and velocities and the torque
that the actuator applied since the previous sample. At each sample it first advances its
states over [t_{k-1}, t_k] with the signals held from sample k-1 (zero-order hold: exact for
the linear filters, forward Euler for the integrals), then evaluates the law at t_k.

Outputs (attributes, names as in the FMU):
    tau_r, tau_l       commanded wheel torque (N.m), before saturation
    xd, yd, thd, vd, wd  reference pose and velocities
    vr, wr             virtual velocities of the kinematic law
    xe, ye, the        pose error (11);  ev, ew  velocity error nu - nu_r
    s_v, s_w           sliding variables;  tauhat_r, tauhat_l  disturbance estimate (N.m)
    eps_v, eps_w       auxiliary state;  saturated  command beyond limit.tau_max;  lyapunov  V of (17)
"""

from math import cos, exp, isfinite, sin

from . import trajectories
from .dynamic import auxiliary_step, filter_step, observer_rate, reaching_acceleration, sliding_variable
from .kinematic import error_rates, kinematic_law, lyapunov, sigmas, tracking_error
from .nominal_model import NominalModel
from .parameters import resolve

OUTPUTS = ("tau_r", "tau_l", "xd", "yd", "thd", "vd", "wd", "vr", "wr", "xe", "ye", "the", "ev", "ew",
           "s_v", "s_w", "tauhat_r", "tauhat_l", "eps_v", "eps_w", "saturated", "lyapunov")


class SampledController:
    """What both laws share: parameters, reference, pose error, the sample clock."""

    def __init__(self, params=None):
        self.params = p = resolve(params)
        self.trajectory = trajectories.from_parameters(p)
        self.model = NominalModel.from_parameters(p)
        self.tau_max = p["limit.tau_max"]
        self.reset()

    def reset(self):
        self.t_prev = None
        for name in OUTPUTS:
            setattr(self, name, 0.0)
        self.saturated = False

    def sample(self, t, x, y, th, v, w, tau_applied_r=0.0, tau_applied_l=0.0):
        """Take the sample at time t and update every output."""
        for name, value in (("x", x), ("y", y), ("theta", th), ("v", v), ("w", w),
                            ("tau_applied_r", tau_applied_r), ("tau_applied_l", tau_applied_l)):
            if not isfinite(value):
                raise ValueError(f"controller input {name} is {value!r} at t = {t!r}: inputs must be finite")
        if self.t_prev is not None:
            dt = t - self.t_prev
            if not dt > 0.0:
                raise ValueError(f"controller samples must advance in time: t = {t!r} after {self.t_prev!r}")
            self._advance(dt, tau_applied_r, tau_applied_l)
        xd, yd, thd, vd, wd, vd_dot, wd_dot = self.trajectory.sample(t)
        xe, ye, the = tracking_error(xd, yd, thd, x, y, th)
        self.xd, self.yd, self.thd, self.vd, self.wd = xd, yd, thd, vd, wd
        self.xe, self.ye, self.the = xe, ye, the
        self._law(xe, ye, the, v, w, vd, wd, vd_dot, wd_dot)
        self.saturated = abs(self.tau_r) > self.tau_max or abs(self.tau_l) > self.tau_max
        self.t_prev = t


class ISMCController(SampledController):
    """The paper's controller: kinematic law (13)-(14), ISMC (26)-(28), observer (33), auxiliary system (35)-(36)."""

    def __init__(self, params=None):
        super().__init__(params)
        p = self.params
        self.k1, self.k2, self.k3 = p["gain.k1"], p["gain.k2"], p["gain.k3"]
        self.sigma1, self.sigma2, self.sigma3 = sigmas(self.k1, self.k2, self.k3)
        self.c_v, self.c_w = p["gain.c_v"], p["gain.c_w"]
        self.lambda1, self.lambda2, self.k_tanh = p["gain.lambda1"], p["gain.lambda2"], p["gain.k_tanh"]
        self.gain_v, self.gain_w = p["observer.gain_v"], p["observer.gain_w"]
        self.k_eps, self.k_s = p["aux.k_eps"], p["aux.k_s"]
        self.use_observer, self.use_aux = p["switch.observer"], p["switch.aux"]
        self.anti_windup = p["switch.anti_windup"]

    def reset(self):
        super().reset()
        self.phi1 = self.phi2 = 0.0
        self.int_v = self.int_w = 0.0
        self.e0_v = self.e0_w = 0.0
        self._held = None  # signals of the last sample, held over the next interval

    def _advance(self, dt, tau_applied_r, tau_applied_l):
        u1, u2 = self._held
        decay = exp(-dt)
        self.phi1 = filter_step(self.phi1, u1, decay)
        self.phi2 = filter_step(self.phi2, u2, decay)
        if not (self.anti_windup and self.saturated):
            self.int_v += dt * self.ev
            self.int_w += dt * self.ew
            if self.use_observer:
                rate_r, rate_l = observer_rate(self.s_v, self.s_w, self.gain_v, self.gain_w, self.model)
                self.tauhat_r += dt * rate_r
                self.tauhat_l += dt * rate_l
        if self.use_aux:
            self.eps_v, self.eps_w = auxiliary_step(self.eps_v, self.eps_w, tau_applied_r, tau_applied_l,
                                                    self.tau_r, self.tau_l, self.k_eps, dt, self.model)

    def _law(self, xe, ye, the, v, w, vd, wd, vd_dot, wd_dot):
        vr, wr, vr_dot, wr_dot, u1, u2 = kinematic_law(xe, ye, the, v, w, vd, wd, vd_dot, wd_dot,
                                                       self.phi1, self.phi2, self.sigma1, self.sigma2, self.sigma3)
        ev, ew = v - vr, w - wr
        if self.t_prev is None:
            self.e0_v, self.e0_w = ev, ew
        s_v = sliding_variable(ev, self.e0_v, self.int_v, self.c_v)
        s_w = sliding_variable(ew, self.e0_w, self.int_w, self.c_w)
        a_v = vr_dot + reaching_acceleration(ev, s_v, self.c_v, self.lambda1, self.lambda2, self.k_tanh)
        a_w = wr_dot + reaching_acceleration(ew, s_w, self.c_w, self.lambda1, self.lambda2, self.k_tanh)
        if self.use_aux:
            a_v += self.k_s * self.eps_v
            a_w += self.k_s * self.eps_w
        m = self.model
        tau_r, tau_l = m.torque(a_v, a_w)
        f_r, f_l = m.friction(v, w)
        self.tau_r = tau_r + f_r + self.tauhat_r
        self.tau_l = tau_l + f_l + self.tauhat_l
        self.vr, self.wr, self.ev, self.ew, self.s_v, self.s_w = vr, wr, ev, ew, s_v, s_w
        self.lyapunov = lyapunov(xe, ye, the, self.phi1, self.phi2, self.k1, self.k2, self.k3)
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
    return {"ismc": ISMCController, "kanayama": KanayamaController}[p["law"]](p)
