"""The least time any controller needs from a start to the reference under the torque limit.

A yardstick for settle times: not a controller. The wheel torques are free functions of time (piecewise
constant on ``knots`` intervals of [0, T], then on intervals of ``hold_step`` over the hold), within
``+-limit.tau_max``, applied to the plant itself (plant/robot.py, its disturbances included) with
``|v| <= v_max`` at every check; for a fixed T, SLSQP looks for torques that meet one of two targets:

- ``"state"``: at T the robot is at the reference's pose with its v and w (from there it can track it);
- ``"band"``: from T on, for ``hold`` s, the robot is within ``tolerance`` of the reference point (what
  the settle time within 1 cm asks of a run, over a finite hold).

Bisection on T between ``low`` and ``high``. The upper end is a trajectory found (the least time is at
most that); at the lower end the solver found none from ``seeds`` random starts (numerical evidence that
less is not possible, not a proof). numpy and scipy: analysis code, never in an FMU step.
"""

import dataclasses
import math

import numpy as np
from scipy.optimize import minimize

from ...controller.trajectories import from_parameters
from ...plant.robot import Robot

SOLVER_STEP = 0.02  # s: the plant's RK4 step here (its torque is held over whole checks anyway)
CHECKS_PER_KNOT = 4  # speed (and, over the hold, distance) checks per torque interval
FEASIBLE = 1e-6  # m (or m/s, rad): what is left of the target that counts as met


@dataclasses.dataclass(frozen=True)
class Bracket:
    target: str
    low: float  # s: no trajectory found at this time (or the lower end given)
    high: float  # s: a trajectory found (math.inf if none up to the upper end given)
    torques: tuple  # (tau_r, tau_l) per interval of the trajectory found at ``high``, N m


class Problem:
    """The torque-to-target map of one scenario's start, for fixed T."""

    def __init__(self, sc, target="band", knots=20, tolerance=0.01, hold=3.0, hold_step=0.25, v_max=None,
                 iterations=500):
        if target not in ("state", "band"):
            raise ValueError(f"target must be 'state' or 'band', got {target!r}")
        self.target, self.knots, self.tolerance, self.iterations = target, knots, tolerance, iterations
        self.hold_knots = round(hold / hold_step) if target == "band" else 0
        self.hold_step = hold_step
        self.tau_max = sc.plant["limit.tau_max"]
        self.v_max = sc.controller["limit.v_max"] if v_max is None else v_max
        self.trajectory = from_parameters(sc.controller)
        self.robot = Robot({**sc.plant, "solver.max_step": SOLVER_STEP})
        self._runs = {}  # SLSQP asks for the target and the constraints at the same torques: each run once

    @property
    def size(self):
        return 2 * (self.knots + self.hold_knots)

    def run(self, duration, u):
        """(t, x, y, theta, v, w) at every check of the torques u (fractions of tau_max) over [0, T + hold]."""
        key = (duration, np.asarray(u, dtype=float).tobytes())
        if key not in self._runs:
            if len(self._runs) > 4 * self.size:
                self._runs.clear()
            self._runs[key] = self._simulate(duration, u)
        return self._runs[key]

    def _simulate(self, duration, u):
        robot = self.robot
        robot.reset()
        rows, t = [(0.0, *robot.state)], 0.0
        steps = [duration / self.knots] * self.knots + [self.hold_step] * self.hold_knots
        for k, h in enumerate(steps):
            tau_r, tau_l = self.tau_max * u[2 * k], self.tau_max * u[2 * k + 1]
            for _ in range(CHECKS_PER_KNOT):
                robot.step(t, h / CHECKS_PER_KNOT, tau_r, tau_l)
                t += h / CHECKS_PER_KNOT
                rows.append((t, *robot.state))
        return rows

    def residual(self, duration, u):
        """What is left of the "state" target at T (pose, v, w), or an empty array for "band"."""
        if self.target != "state":
            return np.zeros(0)
        t, x, y, th, v, w = self.run(duration, u)[-1]
        xd, yd, thd, vd, wd = self.trajectory.sample(t)[:5]
        return np.array([x - xd, y - yd, math.remainder(th - thd, math.tau), v - vd, w - wd])

    def margins(self, duration, u):
        """Constraints >= 0: the speed bound at every check, and for "band" the distance over the hold."""
        rows = self.run(duration, u)
        g = [self.v_max - abs(row[4]) for row in rows]
        for t, x, y, *_ in rows:
            if self.target == "band" and t >= duration - 1e-9:
                xd, yd = self.trajectory.sample(t)[:2]
                g.append(self.tolerance - math.hypot(x - xd, y - yd))
        return np.array(g)

    def attempt(self, duration, u0):
        """(what is left of the target, torques) of one SLSQP solve from u0."""
        res = minimize(lambda u: float(np.sum(self.residual(duration, u) ** 2)), u0, method="SLSQP",
                       bounds=[(-1.0, 1.0)] * self.size,
                       constraints=[{"type": "ineq", "fun": lambda u: self.margins(duration, u)}],
                       options={"maxiter": self.iterations, "ftol": 1e-14})
        left = max(float(np.linalg.norm(self.residual(duration, res.x))),
                   -min(0.0, float(self.margins(duration, res.x).min())))
        return left, res.x


def least_time(problem, low, high, bisections=7, seeds=5, log=None):
    """The :class:`Bracket` of the least time of ``problem`` within [low, high]."""
    if not 0.0 < low < high:
        raise ValueError(f"the bracket to bisect must be 0 < low < high, got low = {low!r} s, high = {high!r} s")
    found = None
    for _ in range(bisections):
        duration = 0.5 * (low + high)
        best = math.inf
        for seed in range(seeds):
            u0 = (found if found is not None and seed == 0
                  else np.random.default_rng(seed).uniform(-1.0, 1.0, problem.size))
            left, u = problem.attempt(duration, u0)
            best = min(best, left)
            if left <= FEASIBLE:
                break
        if log:
            log(f"T = {duration:.3f} s: {'met' if best <= FEASIBLE else 'not met'} (left {best:.2e})")
        if best <= FEASIBLE:
            high, found = duration, u
        else:
            low = duration
    torques = () if found is None else tuple(zip(problem.tau_max * found[0::2], problem.tau_max * found[1::2]))
    return Bracket(problem.target, low, high if found is not None else math.inf, torques)
