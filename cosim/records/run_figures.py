"""The figures of a run (the paper's Figs. 5-13) and of a comparison of runs: their files, the function of
:mod:`.plots` that draws each, and the painter that draws them (:mod:`.painter`).

This module does not load matplotlib: a command names its figures here and its painter's workers, which
have imported it, draw them; the command's own process never spends the time.
"""

from pathlib import Path

from .painter import Painter

PLOTS = f"{__package__}.plots"
# the figures of one run (paper Figs. 5-13), by file stem, in the order they are drawn
RUN_FIGURES = ("fig05_trajectory", "fig06_pose_errors", "fig07_linear_velocity", "fig08_angular_velocity",
               "fig09_velocity_errors", "fig10_torques", "fig11_disturbance_right", "fig12_disturbance_left",
               "fig13_sliding_variables")
# overlays of several runs (paper Figs. 14-16 and more): (file stem, title, quantity, unit, column)
COMPARISON_FIGURES = (
    ("cmp_path_error", "Distance to the path", "|p - p_path|", "m", "path.error"),
    ("cmp_error_x", "Longitudinal error x_e", "x_e", "m", "error.x"),
    ("cmp_error_y", "Lateral error y_e", "y_e", "m", "error.y"),
    ("cmp_error_theta", "Heading error theta_e", "theta_e", "rad", "error.theta"),
    ("cmp_velocity_v", "Linear velocity", "v", "m/s", "velocity.v"),
    ("cmp_velocity_w", "Angular velocity", "w", "rad/s", "velocity.w"),
    ("cmp_torque_right", "Commanded torque, right wheel", "tau_r", "N m", "tau.right"),
    ("cmp_torque_left", "Commanded torque, left wheel", "tau_l", "N m", "tau.left"),
    ("cmp_estimate_right", "Disturbance estimate, right wheel", "tau_d,r", "N m", "estimate.right"),
)


def plot_run(data, out_dir, tau_max=None, controller=None, painter=None):
    """The paper's figures of one run (:data:`RUN_FIGURES`); returns the paths written.

    Parameters
    ----------
    data : numpy structured array
    out_dir : path
    tau_max : float, optional
        Torque limit of the plant, drawn on the torque figure.
    controller : dict, optional
        The run's controller parameters: the bounds of v_r and whether the observer ran and
        was held while saturated, which the figures then say.
    painter : cosim.records.painter.Painter, optional
        Who draws them (several at once in its worker processes); default this process, one after the other.
    """
    out_dir = Path(out_dir)
    controller = controller or {}
    painter = painter or Painter(workers=1)
    data = painter.share(data)
    files = {stem: out_dir / f"{stem}.png" for stem in RUN_FIGURES}
    painter.draw(f"{PLOTS}:trajectory", {"robot": data}, files["fig05_trajectory"])
    painter.draw(f"{PLOTS}:pose_errors", data, files["fig06_pose_errors"])
    painter.draw(f"{PLOTS}:velocity", data, files["fig07_linear_velocity"], "v", "m/s", controller)
    painter.draw(f"{PLOTS}:velocity", data, files["fig08_angular_velocity"], "w", "rad/s", controller)
    painter.draw(f"{PLOTS}:signed_and_log", data, files["fig09_velocity_errors"], "Velocity errors",
                 [("v - v_r", "m/s", {"v - v_r": "error.v"}), ("w - w_r", "rad/s", {"w - w_r": "error.w"})])
    painter.draw(f"{PLOTS}:torques", data, files["fig10_torques"], tau_max)
    for wheel in ("right", "left"):
        stem = next(s for s in RUN_FIGURES if s.endswith(f"disturbance_{wheel}"))
        painter.draw(f"{PLOTS}:disturbance", data, files[stem], wheel, controller)
    painter.draw(f"{PLOTS}:signed_and_log", data, files["fig13_sliding_variables"], "Sliding variables (26)",
                 [("s_v", "m/s", {"s_v": "sliding.v"}), ("s_w", "rad/s", {"s_w": "sliding.w"})])
    return painter.finish()


def plot_comparison(runs, out_dir, tau_max=None, painter=None):
    """Overlays of several runs (dict label -> data): the trajectories and :data:`COMPARISON_FIGURES`
    (:func:`.plots.overlay`); returns the paths written. ``painter`` as for :func:`plot_run`."""
    out_dir = Path(out_dir)
    painter = painter or Painter(workers=1)
    runs = {label: painter.share(data) for label, data in runs.items()}
    painter.draw(f"{PLOTS}:trajectory", runs, out_dir / "cmp_trajectory.png", title="Trajectories")
    for stem, *spec in COMPARISON_FIGURES:
        painter.draw(f"{PLOTS}:overlay", runs, out_dir / f"{stem}.png", tuple(spec), tau_max)
    return painter.finish()
