"""The plant as a state holder: saturates the commanded torque and integrates with RK4.

A step of length h is cut into n = ceil(h / max_step) equal RK4 substeps, with the applied
torque held (zero-order hold) and the disturbance evaluated at each stage time, so that the
result does not depend on how the caller chops time beyond the RK4 truncation error.
"""

from collections import namedtuple
from math import ceil, cos, isfinite, sin

from .dynamics import Coefficients, disturbance, rates, saturate
from .parameters import resolve

STATE_NAMES = ("x", "y", "theta", "v", "w")

Signal = namedtuple("Signal", "name unit description")

INPUTS = (
    Signal("tau.right", "N.m", "commanded torque, right wheel"),
    Signal("tau.left", "N.m", "commanded torque, left wheel"),
)

OUTPUTS = (
    Signal("pose.x", "m", "x position"),
    Signal("pose.y", "m", "y position"),
    Signal("pose.theta", "rad", "heading, not wrapped"),
    Signal("velocity.v", "m/s", "linear velocity"),
    Signal("velocity.w", "rad/s", "angular velocity"),
    Signal("tau_applied.right", "N.m", "torque applied at the right wheel over the last step (saturated)"),
    Signal("tau_applied.left", "N.m", "torque applied at the left wheel over the last step (saturated)"),
    Signal("disturbance.right", "N.m", "disturbance acting at the right wheel in (5), now"),
    Signal("disturbance.left", "N.m", "disturbance acting at the left wheel in (5), now"),
)


class Robot:
    """Differential-drive robot with saturated wheel torques.

    Parameters
    ----------
    params : dict, optional
        Overrides of :data:`plant.parameters.DEFAULTS`, checked on construction.
    """

    def __init__(self, params=None):
        self.params = resolve(params)
        self.coefficients = Coefficients(self.params)
        self.tau_max = self.params["limit.tau_max"]
        self.max_step = self.params["solver.max_step"]
        self.reset()

    def reset(self, time=0.0):
        p = self.params
        self.time = time
        self.state = (p["initial.x"], p["initial.y"], p["initial.theta"], p["initial.v"], p["initial.w"])
        self.tau_applied = (0.0, 0.0)

    def get_state(self):
        """(time, state, applied torque): everything the next step depends on."""
        return self.time, self.state, self.tau_applied

    def set_state(self, state):
        """Restore a tuple from :meth:`get_state`."""
        time, x, tau = state
        if len(x) != len(STATE_NAMES) or len(tau) != 2:
            raise ValueError("plant state must be (time, 5 state values, 2 applied torques)")
        self.time, self.state, self.tau_applied = float(time), tuple(x), tuple(tau)

    def outputs(self):
        """Values of OUTPUTS, in order."""
        return self.state + self.tau_applied + self.disturbance()

    def disturbance(self):
        """The disturbance (right, left) in N.m acting in (5) at the current time and state."""
        return disturbance(self.time, self.state[2], self.coefficients)

    def step(self, t, h, tau_commanded_r, tau_commanded_l):
        """Apply the saturated torques over [t, t + h] and advance the state to t + h.

        The caller owns the clock (t = t0 + k h, not a running sum), as in fmi2DoStep.
        """
        if not h > 0.0 or not isfinite(h):
            raise ValueError(f"plant step must be positive and finite, got h = {h!r}")
        tau_r = saturate(tau_commanded_r, self.tau_max)
        tau_l = saturate(tau_commanded_l, self.tau_max)
        if not (isfinite(tau_r) and isfinite(tau_l)):
            raise ValueError(f"commanded torque must be finite, got ({tau_commanded_r!r}, {tau_commanded_l!r})")
        n = max(1, ceil(h / self.max_step - 1e-9))
        dt = h / n
        half = 0.5 * dt
        c = self.coefficients
        x, y, th, v, w = self.state
        t0 = t
        for i in range(n):
            # classical RK4 on (x, y, theta, v, w); theta' = w, so the heading stages are the w
            # stages, and the two middle stages share the time trigonometry
            t = t0 + i * dt
            cos_mid, sin_mid = cos(t + half), sin(t + half)
            dx1, dy1, dv1, dw1 = rates(cos(t), sin(t), cos(th), sin(th), v, w, tau_r, tau_l, c)
            w2 = w + half * dw1
            th2 = th + half * w
            dx2, dy2, dv2, dw2 = rates(cos_mid, sin_mid, cos(th2), sin(th2), v + half * dv1, w2, tau_r, tau_l, c)
            w3 = w + half * dw2
            th3 = th + half * w2
            dx3, dy3, dv3, dw3 = rates(cos_mid, sin_mid, cos(th3), sin(th3), v + half * dv2, w3, tau_r, tau_l, c)
            w4 = w + dt * dw3
            th4 = th + dt * w3
            dx4, dy4, dv4, dw4 = rates(cos(t + dt), sin(t + dt), cos(th4), sin(th4), v + dt * dv3, w4, tau_r, tau_l, c)
            s = dt / 6.0
            x += s * (dx1 + 2.0 * (dx2 + dx3) + dx4)
            y += s * (dy1 + 2.0 * (dy2 + dy3) + dy4)
            th += s * (w + 2.0 * (w2 + w3) + w4)
            v += s * (dv1 + 2.0 * (dv2 + dv3) + dv4)
            w += s * (dw1 + 2.0 * (dw2 + dw3) + dw4)
        self.time = t0 + h
        self.state = (x, y, th, v, w)
        self.tau_applied = (tau_r, tau_l)
