"""The paper's law as printed, with its errata (docs/derivation.md sections 2-5): ``law = 'paper'``.

State    phi1, phi2 the filters (14); int_v, int_w the integrals of (26) and e0_v, e0_w the errors of the
         first sample; tau_hat the disturbance estimate (33); eps the auxiliary state (35); the filter
         inputs u1, u2 of the last sample, held over the next interval
Inputs   the pose error (11) and the measured (v, w) from :class:`SampledController`, the reference's
         (v_d, w_d, v_d', w_d'), the applied torque (or the controller's model of it, aux.applied_torque)
Output   the commanded torque (36) tau_c = (tau_r, tau_l) and every signal of OUTPUTS on its way
Params   k1, k2, k3 (paper.*), the filter rates beta1 = beta2 = 1; gain.*, observer.gain_*, aux.*,
         switch.* (controller/parameters.py)

Equations as implemented, at each sample t_k (the functions that hold them)::

    advance over [t_{k-1}, t_k]:
        phi_i += (1 - e^(-beta_i h)) (u_i - phi_i)                       (14), exact   dynamic.filter_step
        unless the command saturated (anti-windup):
            int_j += h e_j,   tau_hat += h (-Mbar L s)                   (26), (33)    dynamic.observer_rate
        eps += (1 - e^(-K_eps h)) (Mbar^-1 (sat(tau_c) - tau_c)/K_eps - eps)   (35)    dynamic.auxiliary_step
    law at t_k, with theta_e wrapped to (-pi, pi]:
        (v_r, w_r, v_r', w_r', u1, u2) = (13), (14) at theta_e           kinematic.kinematic_law_rates
        e = nu - nu_r,  s = e - e(0) + c int e                           (26)          dynamic.sliding_variable
        a = nu_r' - c e - lambda1 tanh(k s) - lambda2 s + K_s eps        (28), (36)    dynamic.commanded_acceleration
        tau_c = Mbar a + Vbar nu + tau_hat                               (36)          dynamic.torque_for_acceleration
        saturated = |tau_c| > tau_max at a wheel;   V of (17)                          kinematic.lyapunov

The damped law (controller/damped_law.py) is this law with its parts at the hooks below, each of
which is the identity here: ``_advance_parts`` (its states over the interval), ``_limit_estimate``
(after the estimate integrates), ``_heading`` (the heading error the kinematic law uses),
``_angular_command`` (the angular command the velocity loop tracks), ``_limit_acceleration`` (before
the torque) and ``_allocate`` (the torque, once saturated is known). ``fmu_src/native/controller/paper_law.c``
is the C twin, hook for hook.
"""

from math import exp

from .check import SampleCheck
from .dynamic import (
    auxiliary_step,
    commanded_acceleration,
    filter_step,
    observer_rate,
    saturate,
    sliding_variable,
    torque_for_acceleration,
)
from .kinematic import filter_sigmas, kinematic_law_rates, lyapunov
from .parameters import kinematic_gains
from .sampled import SampledController


class PaperLaw(SampledController):
    """The paper's controller: kinematic law (13)-(14), ISMC (26)-(28), observer (33), auxiliary system (35)-(36)."""

    LAW = "paper"
    STATE = SampledController.STATE + ("phi1", "phi2", "int_v", "int_w", "e0_v", "e0_w", "_held")

    def __init__(self, params=None):
        super().__init__(params)
        p = self.params
        self.k1, self.k2, self.k3, self.beta1, self.beta2 = kinematic_gains(p)  # those of this law only
        self.sigma1, self.sigma2, self.sigma3 = filter_sigmas(self.k1, self.k2, self.k3, self.beta1, self.beta2)
        self.sample_check = SampleCheck(p)
        self.c_v, self.c_w = p["gain.c_v"], p["gain.c_w"]
        self.lambda1, self.lambda2, self.k_tanh = p["gain.lambda1"], p["gain.lambda2"], p["gain.k_tanh"]
        self.gain_v, self.gain_w = p["observer.gain_v"], p["observer.gain_w"]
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
        self._held = None  # signals of the last sample, held over the next interval

    def _check_reference(self, t, vd, wd, vd_dot, wd_dot):
        """(25.1)-(25.5) for the reference sample, against the bounds the gains are certified for."""
        self.excursions, message = self.sample_check(t, vd, wd, vd_dot, wd_dot, self.excursions)
        return message

    def _advance(self, dt, tau_applied_r, tau_applied_l):
        u1, u2 = self._held
        if dt != self._dt:
            self._dt, self._aux_decay = dt, exp(-self.k_eps * dt)
            self._decay1, self._decay2 = exp(-self.beta1 * dt), exp(-self.beta2 * dt)
        self.phi1 = filter_step(self.phi1, u1, self._decay1)
        self.phi2 = filter_step(self.phi2, u2, self._decay2)
        self._advance_parts(dt)
        if not (self.anti_windup and self.saturated):
            self.int_v += dt * self.ev
            self.int_w += dt * self.ew
            if self.use_observer:
                rate_r, rate_l = observer_rate(self.s_v, self.s_w, self.gain_v, self.gain_w, self.model)
                self.tauhat_r += dt * rate_r
                self.tauhat_l += dt * rate_l
                self._limit_estimate()
        if self.use_aux:
            if self.applied_from_model:  # what the actuators applied, if they saturate at limit.tau_max
                tau_applied_r, tau_applied_l = saturate(self.tau_r, self.tau_max), saturate(self.tau_l, self.tau_max)
            self.eps_v, self.eps_w = auxiliary_step(self.eps_v, self.eps_w, tau_applied_r, tau_applied_l,
                                                    self.tau_r, self.tau_l, self.k_eps, self._aux_decay, self.model)

    def _kinematic(self, theta, motion):
        """(v_r, w_r, v_r', w_r', u1, u2) of (13)-(14) at the heading error ``theta``; ``motion`` is
        (x_e, y_e, v, w, v_d, w_d, v_d', w_d')."""
        xe, ye, v, w, vd, wd, vd_dot, wd_dot = motion
        return kinematic_law_rates(xe, ye, theta, v, w, vd, wd, vd_dot, wd_dot, self.phi1, self.phi2,
                                   self.sigma1, self.sigma2, self.sigma3, self.beta1, self.beta2)

    def _law(self, xe, ye, theta_e, v, w, vd, wd, vd_dot, wd_dot):
        motion = (xe, ye, v, w, vd, wd, vd_dot, wd_dot)
        theta_c, theta = self._heading(theta_e)
        vr, wr, vr_dot, wr_dot, u1, u2 = self._kinematic(theta, motion)
        w_c, w_c_dot = self._angular_command(theta_c, theta, wr, wr_dot, motion)
        ev, ew = v - vr, w - w_c
        if self.t_prev is None:
            self.e0_v, self.e0_w = ev, ew
        s_v = sliding_variable(ev, self.e0_v, self.int_v, self.c_v)
        s_w = sliding_variable(ew, self.e0_w, self.int_w, self.c_w)
        aux_v, aux_w = (self.k_s * self.eps_v, self.k_s * self.eps_w) if self.use_aux else (0.0, 0.0)
        a_v, a_w = commanded_acceleration(ev, ew, s_v, s_w, vr_dot, w_c_dot, aux_v, aux_w, self.c_v, self.c_w,
                                          self.lambda1, self.lambda2, self.k_tanh)
        a_v = self._limit_acceleration(a_v, v)
        tau_r, tau_l = torque_for_acceleration(a_v, a_w, v, w, self.tauhat_r, self.tauhat_l, self.model)
        self.saturated = abs(tau_r) > self.tau_max or abs(tau_l) > self.tau_max
        self.tau_r, self.tau_l = self._allocate(tau_r, tau_l, v, vd)
        self.vr, self.wr, self.ev, self.ew, self.s_v, self.s_w = vr, wr, ev, ew, s_v, s_w
        self.theta_h = theta
        self.lyapunov = lyapunov(xe, ye, theta, self.phi1, self.phi2, self.k1, self.k2, self.k3)
        self._held = (u1, u2)

    # -- the hooks: the identity in the paper's law ------------------------------------------------------

    def _advance_parts(self, dt):
        """The states of the law's parts over the interval dt: the paper's law has none."""

    def _limit_estimate(self):
        """The disturbance estimate after it integrated: the paper's law keeps it as it is."""

    def _heading(self, theta_e):
        """(theta_c, theta): the heading error continued from the last sample, and the one the kinematic law uses;
        the paper's law uses theta_e wrapped to (-pi, pi] for both."""
        return theta_e, theta_e

    def _angular_command(self, theta_c, theta, wr, wr_dot, motion):
        """(w_c, w_c'): the angular command the velocity loop tracks, and its rate; the paper's law: (w_r, w_r')."""
        return wr, wr_dot

    def _limit_acceleration(self, a_v, v):
        """The commanded linear acceleration before the torque: the paper's law keeps it."""
        return a_v

    def _allocate(self, tau_r, tau_l, v, vd):
        """The commanded torque, once ``saturated`` says whether it exceeds the limit: the paper's law keeps it."""
        return tau_r, tau_l
