"""PNG figures of runs, in the layout of the paper's Figs. 5-16.

Every function takes result arrays as read by :func:`cosim.records.csv_file.read` (columns of
:data:`cosim.engine.inprocess.RECORDED`, ``time`` first) and writes into a folder, returning the
paths. matplotlib runs on the Agg backend, so no display is needed.
"""

import logging
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)

log = logging.getLogger(__name__)

# one figure per paper figure of a single run: (file stem, title, y label, [(column, label)])
RUN_FIGURES = (
    ("fig06_pose_errors", "Pose errors in the robot frame", "error",
     [("error.x", "x_e (m)"), ("error.y", "y_e (m)"), ("error.theta", "theta_e (rad)")]),
    ("fig07_linear_velocity", "Linear velocity: desired, virtual, actual", "v (m/s)",
     [("reference.v", "v_d"), ("virtual.v", "v_r"), ("velocity.v", "v")]),
    ("fig08_angular_velocity", "Angular velocity: desired, virtual, actual", "w (rad/s)",
     [("reference.w", "w_d"), ("virtual.w", "w_r"), ("velocity.w", "w")]),
    ("fig09_velocity_errors", "Velocity errors", "error",
     [("error.v", "v - v_r (m/s)"), ("error.w", "w - w_r (rad/s)")]),
    ("fig10_torques", "Wheel torques: commanded and applied", "torque (N.m)",
     [("tau.right", "commanded right"), ("tau.left", "commanded left"),
      ("tau_applied.right", "applied right"), ("tau_applied.left", "applied left")]),
    ("fig11_disturbance_right", "Disturbance at the right wheel: estimate and truth", "torque (N.m)",
     [("disturbance.right", "true"), ("estimate.right", "estimate")]),
    ("fig12_disturbance_left", "Disturbance at the left wheel: estimate and truth", "torque (N.m)",
     [("disturbance.left", "true"), ("estimate.left", "estimate")]),
    ("fig13_sliding_variables", "Sliding variables", "s",
     [("sliding.v", "s_v (m/s)"), ("sliding.w", "s_w (rad/s)")]),
)

# overlays of several runs: (file stem, title, y label, column)
COMPARISON_FIGURES = (
    ("cmp_error_x", "Longitudinal error x_e", "x_e (m)", "error.x"),
    ("cmp_error_y", "Lateral error y_e", "y_e (m)", "error.y"),
    ("cmp_error_theta", "Heading error theta_e", "theta_e (rad)", "error.theta"),
    ("cmp_velocity_v", "Linear velocity", "v (m/s)", "velocity.v"),
    ("cmp_velocity_w", "Angular velocity", "w (rad/s)", "velocity.w"),
    ("cmp_torque_right", "Commanded torque, right wheel", "tau_r (N.m)", "tau.right"),
    ("cmp_torque_left", "Commanded torque, left wheel", "tau_l (N.m)", "tau.left"),
    ("cmp_estimate_right", "Disturbance estimate, right wheel", "N.m", "estimate.right"),
)


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    log.debug("wrote %s", path)
    return path


def trajectory(runs, path, title="Trajectory in the plane"):
    """Fig. 5: the reference and each run's path in the x-y plane."""
    fig, ax = plt.subplots(figsize=(6, 6))
    first = next(iter(runs.values()))
    ax.plot(first["reference.x"], first["reference.y"], "k--", lw=1, label="reference")
    for label, data in runs.items():
        ax.plot(data["pose.x"], data["pose.y"], lw=1.2, label=label)
        ax.plot(data["pose.x"][:1], data["pose.y"][:1], "o", ms=4, color=ax.lines[-1].get_color())
    ax.set(xlabel="x (m)", ylabel="y (m)", title=title, aspect="equal")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_run(data, out_dir, tau_max=None):
    """The paper's figures of one run; returns the paths written.

    Parameters
    ----------
    data : numpy structured array
    out_dir : path
    tau_max : float, optional
        Torque limit drawn on the torque figure.
    """
    out_dir = Path(out_dir)
    paths = [trajectory({"robot": data}, out_dir / "fig05_trajectory.png")]
    t = data["time"]
    for stem, title, ylabel, columns in RUN_FIGURES:
        fig, ax = plt.subplots(figsize=(7, 3.5))
        for column, label in columns:
            ax.plot(t, data[column], lw=1, label=label)
        if stem == "fig10_torques" and tau_max is not None:
            for sign in (1, -1):
                ax.axhline(sign * tau_max, color="k", ls=":", lw=0.8)
        ax.set(xlabel="time (s)", ylabel=ylabel, title=title)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, ncol=2)
        paths.append(_save(fig, out_dir / f"{stem}.png"))
    return paths


def plot_comparison(runs, out_dir, tau_max=None):
    """Overlays of several runs (dict label -> data): trajectories and one figure per signal."""
    out_dir = Path(out_dir)
    paths = [trajectory(runs, out_dir / "cmp_trajectory.png", title="Trajectories")]
    for stem, title, ylabel, column in COMPARISON_FIGURES:
        fig, ax = plt.subplots(figsize=(7, 3.5))
        for label, data in runs.items():
            ax.plot(data["time"], data[column], lw=1, label=label)
        if column.startswith("tau.") and tau_max is not None:
            for sign in (1, -1):
                ax.axhline(sign * tau_max, color="k", ls=":", lw=0.8)
        ax.set(xlabel="time (s)", ylabel=ylabel, title=title)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        paths.append(_save(fig, out_dir / f"{stem}.png"))
    return paths
