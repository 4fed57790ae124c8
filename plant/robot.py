"""The plant as a state holder: saturates the commanded torque and integrates with RK4.

A step of length h is cut into n = ceil(h / max_step) equal RK4 substeps, with the applied
torque held (zero-order hold) and the disturbance evaluated at each stage time, so that the
result does not depend on how the caller chops time beyond the RK4 truncation error.
"""

from collections import namedtuple
from math import ceil, isfinite

from .dynamics import Coefficients, derivatives, disturbance, saturate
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
            t = t0 + i * dt
            k1 = derivatives(t, th, v, w, tau_r, tau_l, c)
            k2 = derivatives(t + half, th + half * k1[2], v + half * k1[3], w + half * k1[4], tau_r, tau_l, c)
            k3 = derivatives(t + half, th + half * k2[2], v + half * k2[3], w + half * k2[4], tau_r, tau_l, c)
            k4 = derivatives(t + dt, th + dt * k3[2], v + dt * k3[3], w + dt * k3[4], tau_r, tau_l, c)
            s = dt / 6.0
            x += s * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0])
            y += s * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1])
            th += s * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2])
            v += s * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3])
            w += s * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4])
        self.time = t0 + h
        self.state = (x, y, th, v, w)
        self.tau_applied = (tau_r, tau_l)
