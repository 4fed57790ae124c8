"""PNG figures of runs, in the layout of the paper's Figs. 5-16, drawn to be read (see :mod:`.drawing`).

Every function draws one figure (which figures a run and a comparison have: :mod:`.run_figures`) from
result arrays as read by :func:`cosim.records.csv_file.read` (columns of
:data:`cosim.engine.inprocess.RECORDED`, ``time`` first) into a file, and returns its path. The robot's path,
errors and speeds are its true ones where the plant reports them (:func:`.metrics.truth`); what the
controller measured is drawn beside them where it differs. Each axis holds one quantity with its unit;
errors have a log panel of their magnitude so
that the millimetres of the late error show beside the metres of the start; the reference is drawn
on top in black dashes; limits are lines with a legend entry.
"""


import numpy as np

from . import drawing, layout
from .drawing import LIMIT, REFERENCE
from .metrics import SETTLE_BAND, path_error, settle_time, truth

REFERENCE_OF = {"velocity.v": ("reference.v", "v_d (reference)"), "velocity.w": ("reference.w", "w_d (reference)"),
                "estimate.right": ("disturbance.right", "true disturbance")}
WHEELS = (("right", "tab:blue"), ("left", "tab:orange"))


def trajectory(runs, path, title="Trajectory in the plane"):
    """Fig. 5: the reference and each run's path in the x-y plane, at equal scale in a frame fitted to them.

    Runs whose paths coincide at the figure's resolution are one line, named together in the legend. The
    path's start and end are marked and labelled on the path, the robot's (of a single run) on its line; where
    the law tracked a planned join or a start-up lead, the reference it tracked (from the robot's start to the
    path) is drawn beside the path.
    """
    first = next(iter(runs.values()))
    reference = (first["reference.x"], first["reference.y"])
    the_path = (first["path.x"], first["path.y"]) if "path.x" in first.dtype.names else reference
    joined = not (np.array_equal(the_path[0], reference[0]) and np.array_equal(the_path[1], reference[1]))
    positions = {label: np.stack([truth(d, "pose.x"), truth(d, "pose.y")]) for label, d in runs.items()}
    fig, ax, legend = drawing.plane_axes([reference] + ([the_path] if joined else []) + list(positions.values()), title)
    colours = dict(zip(runs, drawing.COLOURS))
    groups = drawing.coinciding(positions)
    labels = [(the_path[0][0], the_path[1][0], "path", "start", REFERENCE["color"]),
              (the_path[0][-1], the_path[1][-1], "path", "end", REFERENCE["color"])]
    for (names, difference), width in zip(groups, drawing.widths(groups, thinnest=1.6)):
        x, y = positions[names[0]]
        colour = colours[names[0]]
        ax.plot(x, y, color=colour, lw=width, label=drawing.group_label(names, difference, "m"))
        drawing.mark_ends(ax, x, y, colour)
        if len(groups) == 1:  # one robot: its ends are named
            labels += [(x[k], y[k], "robot", what, colour) for k, what in ((0, "start"), (-1, "end"))]
    if joined:
        ax.plot(*the_path, color="tab:gray", lw=1.0, zorder=9, label="path (the reference from the join's end on)")
    ax.plot(*reference, label="reference the law tracks (the join, then the path)" if joined else "reference",
            **REFERENCE)
    drawing.mark_ends(ax, *the_path, REFERENCE["color"], hollow=True, zorder=12)
    layout.label_points(ax, labels)
    handles, _ = ax.get_legend_handles_labels()
    drawing.plane_legend(fig, handles + drawing.end_marker_handles(), legend)
    return drawing.save(fig, path)


def signed_and_log(data, path, title, rows):
    """One row per quantity: the signed values (left) and their magnitude on a log axis (right).

    ``rows`` are (quantity, unit, curves label -> column of ``data``); curves that coincide are drawn once.
    """
    t = data["time"]
    fig, axes = drawing.figure(len(rows), 2, size=(11.5, 2.7 * len(rows) + 0.6), sharex=True)
    palette = iter(drawing.COLOURS)
    for (quantity, unit, columns), (linear, logarithmic) in zip(rows, axes):
        curves = {label: data[column] for label, column in columns.items()}
        magnitudes = []
        for labels, difference in drawing.coinciding(curves):
            colour = next(palette)
            label = drawing.group_label(labels, difference, unit)
            linear.plot(t, curves[labels[0]], color=colour, lw=1.2, label=label)
            magnitudes.append(drawing.log_magnitude(logarithmic, t, curves[labels[0]], f"|{label}|", color=colour,
                                                    lw=1.2))
        drawing.log_limits(logarithmic, magnitudes)
        linear.set_ylabel(f"{quantity} ({unit})")
        logarithmic.set_ylabel(f"|{quantity}| ({unit}), log scale")
        for ax in (linear, logarithmic):
            ax.grid(True, which="both" if ax is logarithmic else "major", alpha=0.3)
        linear.legend(fontsize=8, loc="best")
        logarithmic.legend(fontsize=8, loc="best")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    drawing.suptitle(fig, title)
    return drawing.save(fig, path)


def pose_errors(data, path):
    """Fig. 6: position errors (m) and heading error (rad) on their own axes, each with a log panel.

    The errors x_e, y_e, theta_e are the law's, to the reference it tracks: the path, or first a planned join
    or a start-up lead onto it. Then the labels say so and the distance to the path is drawn beside them.
    """
    t = data["time"]
    position = path_error(data)
    error_x, error_y, error_theta = (truth(data, f"error.{name}") for name in ("x", "y", "theta"))
    tracked = np.hypot(error_x, error_y)
    joined = not np.allclose(tracked, position, rtol=0.0, atol=1e-9)  # a planned join or a start-up lead
    to = "the reference the law tracks (a planned join or lead, then the path)" if joined else "the path"
    fig, axes = drawing.figure(2, 2, size=(11.5, 6.0), sharex=True)
    (signed_m, log_m), (signed_rad, log_rad) = axes
    if joined:
        signed_m.plot(t, position, color="tab:blue", lw=1.4, label="distance to the path")
    signed_m.plot(t, error_x, color="tab:purple" if joined else "tab:blue", lw=1.2,
                  label=f"x_e, to {to}" if joined else "x_e (along the path)")
    signed_m.plot(t, error_y, color="tab:orange", lw=1.2, label="y_e (across)")
    signed_m.set_ylabel("position error (m)")
    drawing.log_magnitude(log_m, t, position, "distance to the path", color="tab:blue", lw=1.2)
    if joined:
        drawing.log_magnitude(log_m, t, tracked, "|e| = hypot(x_e, y_e), to the reference the law tracks",
                              color="tab:purple", lw=1.0, ls="--")
    log_m.axhline(SETTLE_BAND, **{**LIMIT, "label": f"settling band {100 * SETTLE_BAND:g} cm"})
    settled = settle_time(t, position)
    if np.isfinite(settled):
        log_m.axvline(settled, color="gray", lw=1.0, ls="--", label=f"within the band from t = {drawing.fmt(settled)} s")
    drawing.log_limits(log_m, [position])
    log_m.set_ylabel("|e| (m), log scale")
    signed_rad.plot(t, error_theta, color="tab:green", lw=1.2, label=f"theta_e, to {to}" if joined else "theta_e")
    signed_rad.set_ylabel("heading error (rad)")
    heading = drawing.log_magnitude(log_rad, t, error_theta, "|theta_e|", color="tab:green", lw=1.2)
    drawing.log_limits(log_rad, [heading])
    log_rad.set_ylabel("|theta_e| (rad), log scale")
    for ax in axes.ravel():
        ax.grid(True, which="both" if ax.get_yscale() == "log" else "major", alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    drawing.suptitle(fig, "Pose errors in the robot frame")
    return drawing.save(fig, path)


def velocity(data, path, name, unit, controller):
    """Figs. 7-8: the desired velocity (the reference, on top), the virtual one of the kinematic law, the actual one."""
    t = data["time"]
    fig, ((ax,),) = drawing.figure(size=(9.0, 3.6))
    actual, measured = truth(data, f"velocity.{name}"), data[f"velocity.{name}"]
    if not np.array_equal(actual, measured):
        ax.plot(t, measured, color="tab:cyan", lw=0.6, label=f"{name} (measured: what the controller saw)")
    ax.plot(t, actual, color="tab:blue", lw=1.5, label=f"{name} (actual)")
    ax.plot(t, data[f"virtual.{name}"], color="tab:orange", lw=1.1, label=f"{name}_r (virtual, kinematic law)")
    ax.plot(t, data[f"reference.{name}"], label=f"{name}_d (reference)", **REFERENCE)
    if name == "v" and "limit.v_max" in controller:
        for k, bound in enumerate((controller["limit.v_min"], controller["limit.v_max"])):
            ax.axhline(bound, **{**LIMIT, "label": f"bounds of v_r in (25): {drawing.fmt(controller['limit.v_min'])}, "
                                                   f"{drawing.fmt(controller['limit.v_max'])} m/s" if k == 0 else None})
    ax.set(xlabel="time (s)", ylabel=f"{name} ({unit})",
           title=f"{'Linear' if name == 'v' else 'Angular'} velocity: desired, virtual, actual")
    ax.grid(True, alpha=0.3)
    drawing.legend_outside(ax)
    return drawing.save(fig, path)


def _torque_scale(curves, tau_max):
    """(limits of the whole run's panel, whether the torque limit is drawn): the limit is inside every panel,
    unless it is so far beyond the commands that it would flatten them (then its legend entry says so)."""
    limits = drawing.robust_limits(curves, floor=1.5 * tau_max if tau_max else 0.0, keep_inside=tau_max)
    return limits, tau_max is not None and tau_max <= limits[1]


def _torque_limits(ax, tau_max, drawn, curves):
    if tau_max is None:
        return
    if not drawn:
        peak = max(float(np.nanmax(np.abs(c))) for c in curves)
        ax.plot([], [], **{**LIMIT, "label": f"limit +-{drawing.fmt(tau_max)} N m, off the scale (commands within "
                                             f"{drawing.fmt(peak)} N m)"})
        return
    for sign in (1, -1):
        ax.axhline(sign * tau_max, **{**LIMIT, "label": f"limit +-{drawing.fmt(tau_max)} N m" if sign > 0 else None})


def _startup_axes(rows, t, flag, size):
    """Axes of a time figure: the whole run (left) and, if it is short against the run, a zoom on the
    start-up up to past the last ``flag`` (right). Returns the figure, the axes and the zoom window."""
    window = drawing.startup_window(t, flag)
    columns = 1 if window is None else 2
    fig, axes = drawing.figure(rows, columns, size=size, sharex="col",
                               **({"width_ratios": (2.4, 1)} if columns == 2 else {}))
    return fig, axes, window


def _finish_zoom(axes, t, window):
    if window is None:
        return
    for ax in axes[:, 1]:
        ax.set_xlim(t[0], window)
        drawing.fit_y(ax, t[0], window)
    axes[0, 1].set_title(f"start-up, t <= {drawing.fmt(window)} s", fontsize=9)


def torques(data, path, tau_max):
    """Fig. 10: commanded (thin) and applied (broad, = commanded within the limit) torques.

    The whole run is clipped to a scale that the bulk of the samples sets (the command's spike at
    t = 0 is marked at the edge with its peak in the legend); the zoom on the start-up shows it whole.
    """
    t = data["time"]
    saturated = data["saturated"] > 0.5
    commanded = [data["tau.right"], data["tau.left"]]
    limits, drawn = _torque_scale(commanded, tau_max)
    fig, axes, window = _startup_axes(1, t, saturated, size=(11.5, 4.4))
    for ax in axes[0]:
        drawing.shade(ax, t, saturated, "command beyond the limit")
        for wheel, colour in WHEELS:
            ax.plot(t, data[f"tau_applied.{wheel}"], color=colour, lw=4, alpha=0.3,
                    label=f"{wheel}, applied (broad line; = commanded within the limit)")
            ax.plot(t, data[f"tau.{wheel}"], color=colour, lw=1.0, label=f"{wheel}, commanded")
        _torque_limits(ax, tau_max, drawn, commanded)
        ax.set(xlabel="time (s)", ylabel="torque (N m)")
        ax.grid(True, alpha=0.3)
    whole = axes[0, 0]
    for wheel, colour in WHEELS:
        drawing.mark_off_scale(whole, t, data[f"tau.{wheel}"], f"{wheel}, commanded", colour, "N m", limits)
    whole.set_ylim(*limits)
    whole.set_title("Wheel torques: commanded and applied")
    _finish_zoom(axes, t, window)
    drawing.legend_below(fig, axes[0])
    return drawing.save(fig, path)


def _observer_note(controller):
    """What the figure of the estimate must say about how it was produced."""
    if controller.get("law") == "baseline":
        return "the baseline law has no observer: the estimate stays 0"
    if controller.get("switch.observer") is False:
        return "observer switched off: the estimate stays 0"
    return None


def disturbance(data, path, wheel, controller):
    """Figs. 11-12: estimate against the truth, and the observer error on a log axis.

    While the command saturates, the controller holds the observer's integrator (anti-windup by
    conditional integration, controller/sampled.py): the estimate stays at its start value 0
    until the command is first back within the limit. The shaded intervals say so.
    """
    t = data["time"]
    saturated = data["saturated"] > 0.5
    truth, estimate = data[f"disturbance.{wheel}"], data[f"estimate.{wheel}"]
    fig, axes, window = _startup_axes(2, t, saturated, size=(11.5, 6.2))
    note = _observer_note(controller)
    held = note is None and controller.get("switch.anti_windup", True)
    for ax, error_ax in axes.T:
        for a in (ax, error_ax):
            drawing.shade(a, t, saturated, "command saturated: the observer holds its estimate (anti-windup)"
                          if held else "command saturated")
        ax.plot(t, estimate, color="tab:blue", lw=1.3, label="estimate")
        ax.plot(t, truth, label="true disturbance", **REFERENCE)
        error = drawing.log_magnitude(error_ax, t, estimate - truth, "|estimate - true|", color="tab:green", lw=1.2)
        drawing.log_limits(error_ax, [error])
        ax.set_ylabel("torque (N m)")
        error_ax.set(xlabel="time (s)", ylabel="|estimate - true| (N m), log")
        ax.grid(True, alpha=0.3)
        error_ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].set_title(f"Disturbance at the {wheel} wheel: estimate and truth" + (f" ({note})" if note else ""))
    _finish_zoom(axes, t, window)
    drawing.legend_below(fig, axes.ravel())
    return drawing.save(fig, path)


def overlay(runs, path, spec, tau_max):
    """One overlay of several runs (dict label -> data) of one signal: ``spec`` is (title, quantity, unit,
    column) of :data:`.run_figures.COMPARISON_FIGURES`.

    Each run keeps its colour in every figure; runs that coincide on a figure are one line, named
    together in its legend. Errors and the estimate have a log panel of their magnitude (of the
    estimate's error); when the runs saturate only at the start, a zoom shows the start-up.
    """
    title, quantity, unit, column = spec
    colours = dict(zip(runs, drawing.COLOURS))
    first = next(iter(runs.values()))
    t = first["time"]
    saturated = np.any([data["saturated"] > 0.5 for data in runs.values()], axis=0)
    # a planned join or a start-up lead: the law's errors are to the reference it tracks, not to the path
    joined = [label for label, data in runs.items()
              if not np.allclose(np.hypot(truth(data, "error.x"), truth(data, "error.y")), path_error(data), rtol=0.0,
                                 atol=1e-9)]
    curves = {label: truth(data, column) for label, data in runs.items()}
    reference = REFERENCE_OF.get(column)
    logged = None
    if column.startswith("error.") and joined:
        title += (f", to the reference each law tracks\n({', '.join(joined)}: a planned join or lead first; "
                  "the distance to the path: cmp_path_error)")
    if column.startswith("error.") or column == "path.error":
        logged = (f"|{quantity}| ({unit}), log", curves)
    elif column.startswith("estimate."):
        logged = (f"|estimate - true| ({unit}), log",
                  {label: data[column] - data[reference[0]] for label, data in runs.items()})
    fig, axes, window = _startup_axes(1 + (logged is not None), t, saturated, size=(12.0, 3.0 + 2.6 * bool(logged)))
    groups = drawing.coinciding(curves)
    torque = column.startswith("tau.") and tau_max is not None
    if torque:
        limits, drawn = _torque_scale(list(curves.values()), tau_max)
    for ax in axes[0]:
        for (labels, difference), width in zip(groups, drawing.widths(groups)):
            ax.plot(t, curves[labels[0]], color=colours[labels[0]], lw=width,
                    label=drawing.group_label(labels, difference, unit))
        if reference is not None:
            ax.plot(t, first[reference[0]], label=reference[1], **REFERENCE)
        if torque:
            _torque_limits(ax, tau_max, drawn, list(curves.values()))
        ax.set_ylabel(f"{quantity} ({unit})")
    if logged is not None:
        log_groups = drawing.coinciding(logged[1])
        for ax in axes[1]:
            magnitudes = [drawing.log_magnitude(ax, t, logged[1][labels[0]], None, color=colours[labels[0]], lw=width)
                          for (labels, _), width in zip(log_groups, drawing.widths(log_groups))]
            drawing.log_limits(ax, magnitudes)
            ax.set_ylabel(logged[0])
    if torque:
        for label, values in curves.items():
            drawing.mark_off_scale(axes[0, 0], t, values, label, colours[label], unit, limits)
        axes[0, 0].set_ylim(*limits)
    for ax in axes.ravel():
        ax.grid(True, which="both" if ax.get_yscale() == "log" else "major", alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    axes[0, 0].set_title(title)
    _finish_zoom(axes, t, window)
    drawing.legend_below(fig, axes[0, :1])
    return drawing.save(fig, path)
