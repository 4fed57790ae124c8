"""Figures of merit of a run, computed from the recorded rows only.

They are a function of the result file alone, so ``summary.json`` can be recomputed from
``results.csv``. "Late" is the last quarter of the run. Integrals are left Riemann sums over
the recorded rows (each commanded torque is held until the next sample).

Errors are the robot's, not the controller's view of them: where the plant reports its true pose and
speeds (``true_pose.*``, ``true_velocity.*``: a real robot's measured ``pose.*`` and ``velocity.*`` may be
noisy, late or biased), the distance to the path, the tracking error and the speeds are computed from
them (:func:`truth`); ``path.error`` and ``error.*`` are then what the controller measured. A result file
without them (written before the plant had them) is read as it was.
"""

import math

import numpy as np

SETTLE_BAND = 0.01  # m
MONITOR_COLUMNS = ("tracking.lost", "command.chatter")
TWO_PI = 2.0 * math.pi
# the measured columns of the controller's view and the plant's true ones
TRUE_OF = {"pose.x": "true_pose.x", "pose.y": "true_pose.y", "pose.theta": "true_pose.theta",
           "velocity.v": "true_velocity.v", "velocity.w": "true_velocity.w"}


def settle_time(t, position_error, band=SETTLE_BAND):
    """The time from which the position error stays below ``band`` to the end; NaN if it never does."""
    outside = np.flatnonzero(position_error >= band)
    if outside.size == 0:
        return float(t[0])
    if outside[-1] + 1 < len(t):
        return float(t[outside[-1] + 1])
    return math.nan  # never settled


def episode_starts(t, flag):
    """The times at which ``flag`` (a Boolean column, 0 or 1) turns on, the first row included."""
    on = np.asarray(flag) > 0.5
    return t[on & ~np.concatenate(([False], on[:-1]))]


def has_truth(data):
    """Whether the rows hold the plant's true pose and speeds."""
    return all(name in data.dtype.names for name in TRUE_OF.values())


def _wrap(angle):
    """Angles wrapped to (-pi, pi] as controller.kinematic.wrap_angle does (numpy's % is Python's)."""
    angle = np.mod(angle, TWO_PI)
    return np.where(angle > math.pi, angle - TWO_PI, angle)


def truth(data, column):
    """``column`` of the rows as the robot's truth has it.

    With the true pose and speeds recorded: ``pose.*`` and ``velocity.*`` are the true ones; ``path.error`` the
    distance from the true position to the path point (``path.x``, ``path.y``); ``error.x``, ``error.y``,
    ``error.theta`` the tracking error (11) of the true pose to the reference the law tracks (``reference.*``).
    They are computed with the controller's operations, so a run whose measurement is exact gives its
    ``path.error`` and ``error.theta`` bit for bit and its ``error.x``, ``error.y`` to the rounding of numpy's
    cosine and sine. Without the truth, and for any other column: the column as recorded; ``path.error``
    of a file written before the controller had it is hypot(``error.x``, ``error.y``) (then the reference the
    law tracked, which is the path except during a planned join or a start-up lead).
    """
    names = data.dtype.names
    if not has_truth(data):
        if column == "path.error" and column not in names:
            return np.hypot(data["error.x"], data["error.y"])
        return data[column]
    if column in TRUE_OF:
        return data[TRUE_OF[column]]
    x, y, theta = (data[TRUE_OF[f"pose.{name}"]] for name in ("x", "y", "theta"))
    if column == "path.error":
        dx, dy = x - data["path.x"], y - data["path.y"]
        return np.sqrt(dx * dx + dy * dy)
    if column in ("error.x", "error.y"):
        dx, dy = data["reference.x"] - x, data["reference.y"] - y
        c, s = np.cos(theta), np.sin(theta)
        return c * dx + s * dy if column == "error.x" else -s * dx + c * dy
    if column == "error.theta":
        return _wrap(data["reference.theta"] - theta)
    return data[column]


def path_error(data):
    """The distance from the robot to the path point at each row (:func:`truth` of ``path.error``)."""
    return truth(data, "path.error")


def reference_distance(columns):
    """A function of a 2-D array of rows whose columns are named ``columns`` giving, per row, the distance from
    the robot to the reference the law tracks: from the true position where the columns hold it, else
    hypot(``error.x``, ``error.y``). For the checks of divergence while a run goes on."""
    index = {name: i for i, name in enumerate(columns)}
    if all(name in index for name in ("true_pose.x", "true_pose.y", "reference.x", "reference.y")):
        x, y, xd, yd = (index[name] for name in ("true_pose.x", "true_pose.y", "reference.x", "reference.y"))
        return lambda rows: np.hypot(rows[:, xd] - rows[:, x], rows[:, yd] - rows[:, y])
    ex, ey = index["error.x"], index["error.y"]
    return lambda rows: np.hypot(rows[:, ex], rows[:, ey])


def path_distance(columns):
    """A function of a 2-D array of rows whose columns are named ``columns`` giving, per row, the distance from
    the robot to the path point as :func:`path_error` computes it (the same operations, so the same numbers):
    for the checks of a run's settling while it goes on."""
    index = {name: i for i, name in enumerate(columns)}
    if all(name in index for name in TRUE_OF.values()):
        x, y, px, py = (index[name] for name in ("true_pose.x", "true_pose.y", "path.x", "path.y"))

        def distance(rows):
            dx, dy = rows[:, x] - rows[:, px], rows[:, y] - rows[:, py]
            return np.sqrt(dx * dx + dy * dy)
        return distance
    if "path.error" in index:
        return lambda rows: rows[:, index["path.error"]]
    ex, ey = index["error.x"], index["error.y"]
    return lambda rows: np.hypot(rows[:, ex], rows[:, ey])


def summarize(data, tau_max):
    """Metrics of a structured array with the columns that the runners record.

    Parameters
    ----------
    data : numpy structured array
        Columns ``time``, ``path.error`` (or the true pose and ``path.*``), ``error.theta`` (or the true
        heading and ``reference.theta``), ``velocity.v``, ``velocity.w`` (or the true ones), ``tau.right``,
        ``tau.left``, ``tau_applied.right``, ``tau_applied.left``, ``estimate.right``, ``estimate.left``,
        ``disturbance.right``, ``disturbance.left``.
    tau_max : float
        The plant's torque limit (N.m), which turns a commanded torque into the applied one.
    """
    t = data["time"]
    if len(t) < 2:
        raise ValueError("a summary needs at least two recorded rows")
    dt = np.diff(t, append=t[-1])
    late = t >= t[0] + 0.75 * (t[-1] - t[0])
    position_error = path_error(data)
    commanded = np.stack([data["tau.right"], data["tau.left"]])
    excess = np.abs(commanded - np.clip(commanded, -tau_max, tau_max)).sum(axis=0)
    observer_error = np.maximum(np.abs(data["estimate.right"] - data["disturbance.right"]),
                                np.abs(data["estimate.left"] - data["disturbance.left"]))
    settle = settle_time(t, position_error)
    applied = np.stack([data["tau_applied.right"], data["tau_applied.left"]])
    # the controller's own verdicts (its monitor, which also logged a warning at each episode's start);
    # result files written before the controller had them have no such columns
    monitored = {}
    for column in (c for c in MONITOR_COLUMNS if c in data.dtype.names):
        starts, name = episode_starts(t, data[column]), column.replace(".", "_")
        monitored |= {f"{name}_episodes": len(starts), f"{name}_first_s": float(starts[0]) if len(starts) else math.nan}
    return {
        "pos_err_late_max_m": float(position_error[late].max()),
        "heading_err_late_max_rad": float(np.abs(truth(data, "error.theta")[late]).max()),
        "pos_err_final_m": float(position_error[-1]),
        "settle_time_1cm_s": settle,
        "v_abs_max_mps": float(np.abs(truth(data, "velocity.v")).max()),
        "w_abs_max_radps": float(np.abs(truth(data, "velocity.w")).max()),
        "tau_applied_abs_max_Nm": float(np.abs(applied).max()),
        "tau_commanded_abs_max_Nm": float(np.abs(commanded).max()),
        "tau_excess_integral_Nms": float((excess * dt).sum()),
        "saturated_time_fraction": float((excess > 0).mean()),
        "observer_err_late_max_Nm": float(observer_error[late].max()),
    } | monitored
