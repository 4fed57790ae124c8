"""A made-up run of known shape for the figure tests: a circle (a lemniscate from (2, 0)), a robot starting off
it whose error decays, a torque spike at t = 0."""

import math

import numpy as np

from wmr_ismc.cosim.engine.inprocess import RECORDED

TAU_MAX = 0.7
# the columns of a result file without the plant's truth (true_pose.*, true_velocity.*): the figures then draw
# the recorded pose and errors, which these runs set
COLUMNS = tuple(name for name in RECORDED if not name.startswith(("true_pose.", "true_velocity.")))


def made_up_run(n=4001, duration=40.0, peak=4.9, closed=False, joined=False):
    """A circle of radius 2 m (a lemniscate from (2, 0) when ``closed``: its start and end are one point), a robot
    starting 0.5 m off it whose error decays, a torque spike of ``peak`` N m at t = 0."""
    t = np.linspace(0.0, duration, n)
    s = 2 * math.pi * t / duration
    data = {name: np.zeros(n) for name in COLUMNS}
    if closed:
        data["reference.x"], data["reference.y"] = 2 * np.cos(s) / (1 + np.sin(s) ** 2), \
            2 * np.sin(s) * np.cos(s) / (1 + np.sin(s) ** 2)
    else:
        data["reference.x"], data["reference.y"] = 2 * np.cos(0.8 * s), 2 * np.sin(0.8 * s)
    decay = np.exp(-t / 4.0)
    data["pose.x"], data["pose.y"] = data["reference.x"] + 0.5 * decay, data["reference.y"] - 0.3 * decay
    data["path.x"], data["path.y"] = data["reference.x"], data["reference.y"]
    data["error.x"], data["error.y"] = 0.5 * decay, -0.3 * decay
    data["path.error"] = np.hypot(data["error.x"], data["error.y"])
    if joined:  # the law tracks a join: its errors are 0.1 mm while the robot is metres from the path
        data["error.x"], data["error.y"] = 1e-4 * decay, 0.0 * decay
    data["error.theta"] = 0.3 * decay
    data["tau.right"] = peak * np.exp(-t / 0.2) + 0.1 * np.sin(t)
    data["tau.left"] = -data["tau.right"]
    data["tau_applied.right"] = np.clip(data["tau.right"], -TAU_MAX, TAU_MAX)
    data["tau_applied.left"] = -data["tau_applied.right"]
    data["saturated"] = (np.abs(data["tau.right"]) > TAU_MAX).astype(float)
    return np.rec.fromarrays([t] + [data[name] for name in COLUMNS], names=("time",) + COLUMNS)
