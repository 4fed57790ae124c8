"""Figures of merit of a run, computed from the recorded rows only.

They are a function of the result file alone, so ``summary.json`` can be recomputed from
``results.csv``. "Late" is the last quarter of the run. Integrals are left Riemann sums over
the recorded rows (each commanded torque is held until the next sample).
"""

import math

import numpy as np

SETTLE_BAND = 0.01  # m


def settle_time(t, position_error, band=SETTLE_BAND):
    """The time from which the position error stays below ``band`` to the end; NaN if it never does."""
    outside = np.flatnonzero(position_error >= band)
    if outside.size == 0:
        return float(t[0])
    if outside[-1] + 1 < len(t):
        return float(t[outside[-1] + 1])
    return math.nan  # never settled


def path_error(data):
    """The distance from the robot to the path point at each row: ``path.error``, or from ``error.x`` and
    ``error.y`` in a result file written before the controller had that output (then the reference the law
    tracked, which is the path except during a planned join or a start-up lead)."""
    if "path.error" in data.dtype.names:
        return data["path.error"]
    return np.hypot(data["error.x"], data["error.y"])


def summarize(data, tau_max):
    """Metrics of a structured array with the columns that the runners record.

    Parameters
    ----------
    data : numpy structured array
        Columns ``time``, ``path.error``, ``error.theta``, ``velocity.v``, ``velocity.w``,
        ``tau.right``, ``tau.left``, ``tau_applied.right``, ``tau_applied.left``,
        ``estimate.right``, ``estimate.left``, ``disturbance.right``, ``disturbance.left``.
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
    return {
        "pos_err_late_max_m": float(position_error[late].max()),
        "heading_err_late_max_rad": float(np.abs(data["error.theta"][late]).max()),
        "pos_err_final_m": float(position_error[-1]),
        "settle_time_1cm_s": settle,
        "v_abs_max_mps": float(np.abs(data["velocity.v"]).max()),
        "w_abs_max_radps": float(np.abs(data["velocity.w"]).max()),
        "tau_applied_abs_max_Nm": float(np.abs(applied).max()),
        "tau_commanded_abs_max_Nm": float(np.abs(commanded).max()),
        "tau_excess_integral_Nms": float((excess * dt).sum()),
        "saturated_time_fraction": float((excess > 0).mean()),
        "observer_err_late_max_Nm": float(observer_error[late].max()),
    }
