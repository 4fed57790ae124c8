"""The figures say what they show: what can be checked without eyes (frames, scales, legend entries).

The data are made up here with known shapes, so each check has an independent expected value: an
18 m x 3 m path, a torque spike of 4.9 N m at t = 0 against a 0.7 N m limit, an estimate held at 0
while the command saturates, two runs that are the same.
"""

import math

import numpy as np
import pytest

from wmr_ismc.cosim.engine.inprocess import RECORDED
from wmr_ismc.cosim.records import drawing, layout, plots, run_figures

TAU_MAX = 0.7


@pytest.fixture
def figures(monkeypatch):
    """The figures the plot functions would save, by file name, instead of PNG files."""
    saved = {}

    def keep(fig, path):
        saved[path.name] = fig
        return path

    monkeypatch.setattr(drawing, "save", keep)
    return saved


# the columns of a result file without the plant's truth (true_pose.*, true_velocity.*): the figures then draw
# the recorded pose and errors, which these made-up runs set
COLUMNS = tuple(name for name in RECORDED if not name.startswith(("true_pose.", "true_velocity.")))


def made_up_run(duration=60.0, n=6001, offset=0.05):
    """An S-curve 18 m long and 3 m wide, a robot 5 cm to its side whose error decays from 1 m to 1 mm,
    a torque command of 4.9 N m at t = 0 that saturates for the first 3 s."""
    t = np.linspace(0.0, duration, n)
    data = {name: np.zeros(n) for name in COLUMNS}
    data["reference.x"] = 18.0 * t / duration
    data["reference.y"] = 1.5 * np.sin(2 * math.pi * data["reference.x"] / 9.0)
    data["pose.x"], data["pose.y"] = data["reference.x"], data["reference.y"] + offset
    data["path.x"], data["path.y"] = data["reference.x"], data["reference.y"]  # no join: the path is the reference
    data["error.x"] = np.exp(-t / 8.7)  # 1 m to 1 mm over the run
    data["path.error"] = data["error.x"]
    data["error.theta"] = 0.5 * np.exp(-t / 8.7)
    data["tau.right"] = np.where(t < 3.0, 4.9 * np.exp(-t) + TAU_MAX, 0.1 * np.sin(t))
    data["tau.left"] = -data["tau.right"]
    data["tau_applied.right"] = np.clip(data["tau.right"], -TAU_MAX, TAU_MAX)
    data["tau_applied.left"] = -data["tau_applied.right"]
    data["saturated"] = (t < 3.0).astype(float)
    data["disturbance.right"] = data["disturbance.left"] = 0.1 * np.cos(0.5 * t)
    data["estimate.right"] = np.where(t < 3.0, 0.0, data["disturbance.right"] + 1e-3 * np.exp(-t))
    data["reference.v"] = np.full(n, 0.3)
    return np.rec.fromarrays([t] + [data[name] for name in COLUMNS], names=("time",) + COLUMNS)


def _legend_texts(fig):
    texts = [t.get_text() for legend in fig.legends for t in legend.get_texts()]
    return texts + [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]


def test_the_path_fills_a_frame_of_its_own_shape_at_equal_scale(figures, tmp_path):
    data = made_up_run()
    plots.trajectory({"robot": data}, tmp_path / "t.png")
    fig = figures["t.png"]
    ax = fig.axes[0]
    fig.canvas.draw()  # the equal aspect settles the limits at draw time
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert ax.get_aspect() == 1.0
    xs = np.concatenate([data["pose.x"], data["reference.x"]])
    ys = np.concatenate([data["pose.y"], data["reference.y"]])
    assert x0 < xs.min() and xs.max() < x1 and y0 < ys.min() and ys.max() < y1
    # not a thin strip in a square frame: the frame is at most a little wider and taller than the path
    assert (x1 - x0) / np.ptp(xs) < 1.2 and (y1 - y0) / np.ptp(ys) < 1.8
    # the reference is on top of the robot's line and has a legend entry; start and end are labelled
    lines = {line.get_label(): line for line in ax.lines}
    assert lines["reference"].get_zorder() > lines["robot"].get_zorder()
    layout.arrange(fig)  # what saving does: the labels of the ends are placed then
    labels = {text.get_text() for text in ax.texts}
    assert {"robot start", "robot end", "path start", "path end"} <= labels


def test_torques_have_the_limits_in_the_legend_and_a_spike_off_the_scale(figures, tmp_path):
    run_figures.plot_run(made_up_run(), tmp_path, tau_max=TAU_MAX)
    fig = figures["fig10_torques.png"]
    texts = _legend_texts(fig)
    assert f"limit +-{TAU_MAX:g} N m" in texts
    assert any("off scale, peak 5.6 N m at t = 0 s" in text for text in texts)  # 4.9 + 0.7 at t = 0
    whole, zoom = fig.axes[:2]
    assert TAU_MAX < whole.get_ylim()[1] < 5.6  # the spike does not set the scale of the whole run...
    assert zoom.get_ylim()[1] >= 5.6 and zoom.get_xlim()[1] <= 6.0  # ...the start-up zoom shows it whole


def test_errors_have_one_unit_per_axis_and_a_log_panel(figures, tmp_path):
    run_figures.plot_run(made_up_run(), tmp_path, tau_max=TAU_MAX)
    for name in ("fig06_pose_errors.png", "fig09_velocity_errors.png", "fig13_sliding_variables.png"):
        axes = figures[name].axes
        assert [ax.get_yscale() for ax in axes] == ["linear", "log"] * (len(axes) // 2), name
        for ax in axes:
            units = [u for u in ("(m)", "(rad)", "(m/s)", "(rad/s)") if u in ax.get_ylabel()]
            assert len(units) == 1, (name, ax.get_ylabel())
    log_m = figures["fig06_pose_errors.png"].axes[1]
    bottom, top = log_m.get_ylim()
    assert bottom < 2e-3 and top > 1.0  # from the 1 m start down to the millimetres of the end


def test_the_held_estimate_is_explained(figures, tmp_path):
    run_figures.plot_run(made_up_run(), tmp_path, tau_max=TAU_MAX,
                         controller={"switch.observer": True, "law": "paper"})
    assert any("holds its estimate" in text for text in _legend_texts(figures["fig11_disturbance_right.png"]))
    run_figures.plot_run(made_up_run(), tmp_path, tau_max=TAU_MAX,
                         controller={"switch.observer": False, "law": "paper"})
    assert "observer switched off" in figures["fig11_disturbance_right.png"].axes[0].get_title()


def test_runs_that_coincide_are_one_line_named_together(figures, tmp_path):
    same, other = made_up_run(), made_up_run(offset=0.5)
    run_figures.plot_comparison({"a": same, "b": same.copy(), "c": other}, tmp_path, tau_max=TAU_MAX)
    texts = _legend_texts(figures["cmp_trajectory.png"])
    assert "a, b (identical)" in texts and "c" in texts and "reference" in texts
    labels = [line.get_label() for line in figures["cmp_trajectory.png"].axes[0].lines]
    assert labels.count("a, b (identical)") == 1 and "a" not in labels and "b" not in labels
    nearly = made_up_run(offset=0.05 + 1e-4)  # 0.1 mm apart on a 3 m wide path: one line on the figure
    groups = drawing.coinciding({"a": np.stack([same["pose.x"], same["pose.y"]]),
                                 "d": np.stack([nearly["pose.x"], nearly["pose.y"]])})
    assert groups == [(["a", "d"], pytest.approx(1e-4))]
    assert drawing.group_label(*groups[0], "m") == "a, d (coincide, within 0.1 mm)"


def test_errors_to_a_planned_join_are_said_to_be_so_and_the_distance_to_the_path_is_drawn(figures, tmp_path):
    """A run whose law tracks a join (its errors are to the join, not to the path) is named in the error overlays'
    titles; cmp_path_error draws path.error for every run; with no join no such note."""
    plain, joined = made_up_run(), made_up_run()
    joined["path.error"] = joined["path.error"] + 0.3  # the law's reference is not the path here
    run_figures.plot_comparison({"plain": plain, "joined": joined}, tmp_path, tau_max=TAU_MAX)
    title = figures["cmp_error_x.png"].axes[0].get_title()
    assert "joined: a planned join or lead first" in title and "plain" not in title
    drawn = [line.get_ydata() for line in figures["cmp_path_error.png"].axes[0].lines]
    assert any(np.array_equal(y, joined["path.error"]) for y in drawn)
    assert any(np.array_equal(y, plain["path.error"]) for y in drawn)
    run_figures.plot_comparison({"plain": plain, "again": plain.copy()}, tmp_path, tau_max=TAU_MAX)
    assert figures["cmp_error_x.png"].axes[0].get_title() == "Longitudinal error x_e"
