"""The default law, ``law = 'damped'``: the paper's law (controller/paper_law.py) with pole-placed filter
rates and named parts, each at one of the paper's law's hooks (docs/derivation.md section 16 lists them
with what each is for and what measured it).

Gains     k1, k2, k3, beta1, beta2 (damped.*): the filters (14) at rates beta_i, placed (section 8, change 1)
Parts, in the order a sample meets them (the hook; the module that holds its equations):

    start plan: join      at the first sample, a joining reference planned in time from the robot's pose and
                          speeds to the path, tracked until it ends (_start, _tracked; controller/join.py)
    start plan: lead      where no join is planned and the robot faces against a path that comes towards it,
                          the path read ahead, merging with it (_start, _tracked; controller/lead.py)
    heading continuation  theta_h continued from sample to sample past +-pi, and moved by 2 pi towards zero
    and hysteresis        only beyond pi + delta (_heading; controller/heading.py)
    bumpless transfer     an offset (o, o') takes up the jump of (w_r, w_r') at a hysteresis jump and fades
                          (_angular_command, _advance_parts; controller/heading.py)
    speed limiter         v' <= g (v_max - v), v' >= -g (v_max + v) (_limit_acceleration; controller/speed_limits.py)
    linear-first          a command above the limit keeps its linear part before its turning part, blended in
    allocation            near v_max and at a stop (_allocate; controller/speed_limits.py)
    estimate bound        the disturbance estimate within +-observer.limit per wheel (_limit_estimate;
                          dynamic.saturate)

State     the paper's law's, and o' (o is the output bumpless.w, theta_h heading.continued); the first sample's
          time, the join (join.FIELDS, or ()) and the lead chosen there.

A new part is a module of its own (its C twin of the same name in fmu_src/native/controller/), its
parameters in the table, its state in STATE and a method here at the hook it needs; a hook point the
paper's law lacks is one identity method there (and its slot in the C law table, paper_law.c).
``fmu_src/native/controller/damped_law.c`` is the C twin, part for part.
"""

from . import join
from .dynamic import saturate
from .heading import continued_heading, hysteresis_jump, offset_step
from .lead import lead_merge_time, read_ahead, start_lead
from .paper_law import PaperLaw
from .speed_limits import linear_first_blend, linear_first_weight, speed_limited


class DampedLaw(PaperLaw):
    """The paper's law with filter rates, heading continuation and hysteresis with bumpless transfer, speed
    limiter, linear-first allocation, estimate bound and a start plan (join, lead)."""

    LAW = "damped"
    STATE = PaperLaw.STATE + ("off_w_dot", "t_start", "join", "lead")

    def __init__(self, params=None):
        super().__init__(params)
        p = self.params
        self.hysteresis, self.bumpless_rate = p["heading.hysteresis"], p["heading.bumpless_rate"]
        self.v_max, self.speed_rate, self.speed_band = p["limit.v_max"], p["limit.speed_rate"], p["limit.speed_band"]
        self.estimate_limit = p["observer.limit"]
        # a reference from the inputs has no future to plan on
        self.join_max = p["start.join_max"] if self.trajectory is not None else 0.0
        self.lead_max = p["start.lead_max"] if self.trajectory is not None else 0.0

    def reset(self):
        super().reset()
        self.off_w_dot = 0.0
        self.t_start = self.lead = 0.0
        self.join = ()

    # -- start plan: join, lead ------------------------------------------------------------------------

    def _start(self, t, x, y, theta, v, w):
        self.t_start = t
        if self.join_max:
            self.join = join.plan(self.trajectory, t, x, y, theta, v, w, self.join_max, self.model, self.tau_max,
                                  self.v_max)
        if self.lead_max and not self.join:
            self.lead = start_lead(self.trajectory, t, x, y, theta, self.lead_max)

    def _tracked(self, t, t_read, held, on_path):
        since_start = t - self.t_start
        if since_start < join.duration(self.join):
            return join.sample(self.join, since_start)
        if self.lead and since_start < lead_merge_time(self.lead):
            return read_ahead(self.trajectory, t_read, since_start, self.lead, held)
        return on_path

    # -- heading continuation and hysteresis, bumpless transfer ---------------------------------------------

    def _heading(self, theta_e):
        theta_c = theta_e if self.t_prev is None else continued_heading(theta_e, self.theta_h)
        return theta_c, hysteresis_jump(theta_c, self.hysteresis)

    def _angular_command(self, theta_c, theta, wr, wr_dot, motion):
        if theta != theta_c:
            # the offset takes up the jump of w_r and w_r', so that the command stays continuous
            _, wr_c, _, wr_dot_c, _, _ = self._kinematic(theta_c, motion)
            self.off_w += wr_c - wr
            self.off_w_dot += wr_dot_c - wr_dot
        return wr + self.off_w, wr_dot + self.off_w_dot

    def _advance_parts(self, dt):
        self.off_w, self.off_w_dot = offset_step(self.off_w, self.off_w_dot, self.bumpless_rate, dt)

    # -- speed limiter, linear-first allocation -------------------------------------------------------------

    def _limit_acceleration(self, a_v, v):
        return speed_limited(a_v, v, self.v_max, self.speed_rate)

    def _allocate(self, tau_r, tau_l, v, vd):
        if not self.saturated:
            return tau_r, tau_l
        weight = linear_first_weight(v, vd, self.v_max, self.speed_band)
        return linear_first_blend(tau_r, tau_l, weight, self.tau_max)

    # -- estimate bound ------------------------------------------------------------------------------------

    def _limit_estimate(self):
        # a wound-up estimate would hold the command in saturation
        self.tauhat_r = saturate(self.tauhat_r, self.estimate_limit)
        self.tauhat_l = saturate(self.tauhat_l, self.estimate_limit)
