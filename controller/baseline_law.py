"""The baseline, ``law = 'baseline'``: Kanayama's kinematic law with a computed-torque velocity loop
(docs/derivation.md section 7), for comparison with the paper's.

State    none: the law is static
Inputs   the pose error (11) and the measured (v, w), the reference's (v_d, w_d, v_d', w_d')
Output   the commanded torque (tau_r, tau_l), the virtual velocities and the velocity errors
Params   k_x (1/s), k_y (1/m2), k_theta (1/m), k_p (1/s) (baseline.*)

Equations as implemented, with (x_e', y_e', theta_e') of (12) (kinematic.error_rates)::

    v_r = v_d cos theta_e + k_x x_e,   w_r = w_d + v_d (k_y y_e + k_theta sin theta_e)
    v_r' = v_d' cos theta_e - v_d sin theta_e theta_e' + k_x x_e'
    w_r' = w_d' + v_d' (k_y y_e + k_theta sin theta_e) + v_d (k_y y_e' + k_theta cos theta_e theta_e')
    tau_c = Mbar (nu_r' - k_p (nu - nu_r)) + Vbar nu

``fmu_src/native/controller/baseline_law.c`` is its C twin.
"""

from math import cos, sin

from .kinematic import error_rates
from .sampled import SampledController


class BaselineLaw(SampledController):
    """Kanayama's kinematic law with a computed-torque velocity loop."""

    LAW = "baseline"

    def __init__(self, params=None):
        super().__init__(params)
        p = self.params
        self.k_x, self.k_y, self.k_theta = p["baseline.k_x"], p["baseline.k_y"], p["baseline.k_theta"]
        self.k_p = p["baseline.k_p"]

    def _advance(self, dt, tau_applied_r, tau_applied_l):
        pass  # the baseline law is static

    def _law(self, xe, ye, theta_e, v, w, vd, wd, vd_dot, wd_dot):
        dxe, dye, dtheta_e = error_rates(xe, ye, theta_e, v, w, vd, wd)
        cos_e, sin_e = cos(theta_e), sin(theta_e)
        lateral = self.k_y * ye + self.k_theta * sin_e
        vr = vd * cos_e + self.k_x * xe
        wr = wd + vd * lateral
        vr_dot = vd_dot * cos_e - vd * sin_e * dtheta_e + self.k_x * dxe
        wr_dot = wd_dot + vd_dot * lateral + vd * (self.k_y * dye + self.k_theta * cos_e * dtheta_e)
        ev, ew = v - vr, w - wr
        tau_r, tau_l = self.model.torque(vr_dot - self.k_p * ev, wr_dot - self.k_p * ew)
        f_r, f_l = self.model.friction(v, w)
        self.tau_r, self.tau_l = tau_r + f_r, tau_l + f_l
        self.vr, self.wr, self.ev, self.ew = vr, wr, ev, ew
