"""How the figures are laid out and cut to their pixels (cosim/records/layout.py), checked on the drawn figure.

The lines are decimated to the first, last, lowest and highest point of each pixel column: checked against
the extremes of each column computed here one column at a time, and against the rendered pixels of the
whole line. The layout is checked on what the renderer drew: every text inside the figure, no two texts of
different axes on top of each other, the labels of points apart. The made-up runs have known shapes, so each
expected value is independent of the code under test.
"""

import math

import numpy as np
import pytest

from made_up_runs import TAU_MAX, made_up_run
from wmr_ismc.cosim.records import drawing, layout, plots


@pytest.fixture
def saved(monkeypatch):
    """The figures the plot functions saved, by file name, after saving (laid out and drawn as written)."""
    figures = {}
    original = drawing.save

    def keep(fig, path):
        figures[path.name] = fig
        return original(fig, path)

    monkeypatch.setattr(drawing, "save", keep)
    return figures


def _tick_labels(axis):
    """The tick labels the axis draws: those of ticks inside its limits (matplotlib keeps others, undrawn)."""
    low, high = sorted(axis.get_view_interval())
    slack = 1e-9 * max(abs(low), abs(high))
    return [tick.label1 for tick in axis.get_major_ticks() + axis.get_minor_ticks()
            if low - slack <= tick.get_loc() <= high + slack and tick.label1.get_visible() and tick.label1.get_text()]


def _texts(fig):
    """Every text the figure draws: titles, axis labels, offset texts, drawn tick labels, notes, legends."""
    texts = list(fig.texts) + [t for legend in fig.legends for t in legend.get_texts()]
    for ax in fig.axes:
        texts += [ax.title, ax.xaxis.label, ax.yaxis.label, ax.xaxis.get_offset_text(), ax.yaxis.get_offset_text(),
                  *ax.texts, *_tick_labels(ax.xaxis), *_tick_labels(ax.yaxis)]
        if ax.get_legend() is not None:
            texts += ax.get_legend().get_texts()
    return [t for t in texts if t.get_visible() and t.get_text().strip()]


def test_every_text_of_every_figure_of_a_run_is_inside_its_figure(saved, tmp_path):
    from wmr_ismc.cosim.records import run_figures

    run_figures.plot_run(made_up_run(), tmp_path, tau_max=TAU_MAX)
    assert len(saved) == 9
    for name, fig in saved.items():
        renderer = fig.canvas.get_renderer()
        width, height = fig.bbox.width, fig.bbox.height
        for text in _texts(fig):
            box = text.get_window_extent(renderer)
            assert box.x0 >= -1 and box.y0 >= -1 and box.x1 <= width + 1 and box.y1 <= height + 1, \
                (name, text.get_text(), box.bounds)


def test_no_axis_label_or_title_of_one_axes_runs_into_another_axes(saved, tmp_path):
    """The margins the layout gives each axes hold its labels: none overlaps a neighbouring axes' frame."""
    from wmr_ismc.cosim.records import run_figures

    run_figures.plot_run(made_up_run(), tmp_path, tau_max=TAU_MAX)
    for name, fig in saved.items():
        renderer = fig.canvas.get_renderer()
        frames = [(ax, ax.get_window_extent(renderer)) for ax in fig.axes]
        for ax in fig.axes:
            own = [ax.yaxis.label, ax.xaxis.label, ax.title, *_tick_labels(ax.yaxis), *_tick_labels(ax.xaxis)]
            for text in own:
                if not (text.get_visible() and text.get_text()):
                    continue
                box = text.get_window_extent(renderer)
                for other, frame in frames:
                    if other is not ax:
                        assert not box.overlaps(frame), (name, text.get_text())


def _column_extremes(x, y, limits, columns):
    """For each pixel column with points: (its lowest value, its highest), one column at a time."""
    low, high = limits
    out = {}
    for xi, yi in zip(x, y):
        c = min(max(math.floor((xi - low) / (high - low) * columns), -1), 800)
        lo, hi = out.get(c, (math.inf, -math.inf))
        out[c] = (min(lo, yi), max(hi, yi))
    return out


def test_decimation_keeps_each_pixel_columns_extremes_and_the_gaps():
    rng = np.random.default_rng(7)
    x = np.linspace(0.0, 40.0, 40001)
    y = np.sin(x) + 0.05 * rng.standard_normal(x.size)
    y[12345] = 9.0  # a one-sample spike: it must stay
    y[20000:20010] = np.nan  # a gap: it must stay a gap
    keep = layout.pixel_extremes(np.floor(x / 40.0 * 800), y, (-1, 800))
    kept_x, kept_y = x[keep], y[keep]
    assert keep[0] and keep[-1] and keep[12345] and np.isnan(kept_y).sum() == 10
    assert keep.sum() <= 4 * 801 + 30  # at most four a column, and the gap's points and neighbours
    finite = ~np.isnan(y)
    expected = _column_extremes(x[finite], y[finite], (0.0, 40.0), 800)
    got = _column_extremes(kept_x[~np.isnan(kept_y)], kept_y[~np.isnan(kept_y)], (0.0, 40.0), 800)
    assert got == expected


def _pixels(x, y, decimated):
    """The darkness (0 white .. 255 black) of the pixels inside the frame of a figure of the line (x, y)."""
    fig, ((ax,),) = drawing.figure(size=(9.0, 3.4))
    ax.plot(x, y, lw=1.0, color="black")
    ax.set_xlim(0.0, 40.0)
    ax.set_ylim(-2.0, 10.0)
    layout.arrange(fig)
    if decimated:
        layout.decimate(fig)
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)
    frame = ax.get_window_extent()
    top, bottom = int(fig.bbox.height - frame.y1) + 2, int(fig.bbox.height - frame.y0) - 2
    return 255 - image[top:bottom, int(frame.x0) + 2:int(frame.x1) - 2].min(axis=2), len(ax.lines[0].get_xdata())


def test_a_decimated_line_covers_the_pixels_of_the_whole_line():
    rng = np.random.default_rng(3)
    x = np.linspace(0.0, 40.0, 40001)
    y = np.sin(3 * x) + 0.3 * rng.standard_normal(x.size)
    y[30000] = 9.5  # a spike a sample wide
    whole, n_whole = _pixels(x, y, decimated=False)
    cut, n_cut = _pixels(x, y, decimated=True)
    assert n_whole == 40001 and n_cut < 40001 / 8  # it was cut

    def grown(mask):
        """The pixels of ``mask`` and those beside them (one pixel in any direction)."""
        padded = np.pad(mask, 1)
        return np.any([padded[1 + dy:padded.shape[0] - 1 + dy, 1 + dx:padded.shape[1] - 1 + dx]
                       for dy in (-1, 0, 1) for dx in (-1, 0, 1)], axis=0)

    line, line_cut = whole > 128, cut > 128  # half a pixel covered or more
    # every pixel either line covers is at most a pixel from one the other covers: the same shape, the same
    # peaks; a steep stroke (1.4 px wide) joins its column's extremes at other slopes, so it may shade the
    # neighbouring column a pixel further or nearer
    assert line.sum() > 10000
    inside = (slice(1, -1), slice(1, -1))  # a pixel on the crop's edge has neighbours beyond it
    assert not (line_cut & ~grown(line))[inside].any() and not (line & ~grown(line_cut))[inside].any()
    rows = np.arange(line.shape[0])[:, np.newaxis]
    tops, tops_cut = (np.where(drawn, rows, line.shape[0]).min(axis=0) for drawn in (line, line_cut))
    assert tops.min() == tops_cut.min() < 0.2 * whole.shape[0]  # the spike's top, near the frame's
    assert abs(int(tops.argmin()) - int(tops_cut.argmin())) <= 1


def test_the_path_s_ends_are_labelled_on_the_path_once_each_and_labels_do_not_overlap(saved, tmp_path):
    plots.trajectory({"robot": made_up_run(closed=True)}, tmp_path / "t.png")
    fig = saved["t.png"]
    ax = fig.axes[0]
    renderer = fig.canvas.get_renderer()
    texts = [t for t in ax.texts if t.get_text()]
    words = [t.get_text() for t in texts]
    # the lemniscate's start and end are one point: one label for both; the robot's start is its own
    assert words.count("path start and end") == 1 and "robot start" in words and "robot end" in words
    assert not any("reference" in w for w in words)
    boxes = [t.get_window_extent(renderer) for t in texts]
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert not a.overlaps(b), words
    start = ax.transData.transform((made_up_run(closed=True)["pose.x"][0], made_up_run(closed=True)["pose.y"][0]))
    robot = boxes[words.index("robot start")]
    assert np.hypot(*(np.array([robot.x0 + robot.width / 2, robot.y0 + robot.height / 2]) - start)) < 80  # beside it


def test_the_torque_limit_is_inside_every_panel_or_said_to_be_off_the_scale(saved, tmp_path):
    data = made_up_run(peak=0.5)  # the commands stay below the 0.7 N m limit
    plots.torques(data, tmp_path / "a.png", TAU_MAX)
    for ax in saved["a.png"].axes:
        assert ax.get_ylim()[1] > TAU_MAX and ax.get_ylim()[0] < -TAU_MAX
    plots.torques(data, tmp_path / "b.png", 100.0)  # a limit 200 times the commands: it would flatten them
    fig = saved["b.png"]
    assert all(ax.get_ylim()[1] < 10.0 for ax in fig.axes)
    labels = [t.get_text() for legend in fig.legends for t in legend.get_texts()]
    assert any(label.startswith("limit +-100 N m, off the scale") for label in labels), labels


def test_errors_to_a_planned_join_say_so_and_show_the_distance_to_the_path(saved, tmp_path):
    plots.pose_errors(made_up_run(joined=True), tmp_path / "j.png")
    signed = saved["j.png"].axes[0]
    labels = [line.get_label() for line in signed.lines]
    assert "distance to the path" in labels
    assert any(label.startswith("x_e, to the reference the law tracks") for label in labels)
    assert signed.get_ylim()[1] > 0.5  # the 0.58 m to the path is in the frame, not only the 0.1 mm to the join
    plots.pose_errors(made_up_run(), tmp_path / "p.png")
    assert [line.get_label() for line in saved["p.png"].axes[0].lines][:2] == ["x_e (along the path)", "y_e (across)"]


def test_a_legend_below_too_wide_for_its_figure_takes_fewer_columns(saved, tmp_path):
    fig, ((ax,),) = drawing.figure(size=(5.0, 3.0))
    for k in range(4):
        ax.plot([0, 1], [k, k + 1], label=f"curve {k} with a label long enough to fill a third of the figure")
    drawing.legend_below(fig, [ax], ncol=3)
    drawing.save(fig, tmp_path / "l.png")
    legend = saved["l.png"].legends[0]
    box = legend.get_window_extent(fig.canvas.get_renderer())
    assert box.x0 >= 0 and box.x1 <= fig.bbox.width
