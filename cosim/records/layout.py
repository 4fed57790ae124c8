"""Where a figure's parts go, from the few texts that set the margins, and its long lines cut to its pixels.

matplotlib's constrained layout measures every artist of a figure, every tick of every axis (which it
creates for that), in two passes, and solves for the margins: half of the time of one of this tool's
figures (docs/performance.md). :func:`arrange` sets the margins of the figure's grid from what each
axes holds at its edges: the widest tick label (the strings of the axis' locator and formatter at its
limits, measured as text: no tick is created for it), the axis labels, the title, the offset text; and
per figure from the suptitle and the legends outside the axes (:func:`place`: below the grid, right of
it, or right of one axes). Every axes of a figure is in one grid (:func:`cosim.records.drawing.figure`).

:func:`decimate` keeps, per pixel column of its axes, the first, last, lowest and highest point of a
long line (the M4 aggregation): the line through them reaches every column's extremes, so no peak or
spike is lost, and covers the whole line's pixels to within one (a steep stroke joins a column's extremes
at other slopes), with at most four points a column where 40,001 samples would be drawn on top of each
other.
"""

import functools
import weakref

import numpy as np
from matplotlib import rcParams
from matplotlib.backends.backend_agg import RendererAgg
from matplotlib.font_manager import FontProperties

PAD_PT = 5.0  # between a decoration and the figure's edge, and between the decorations of neighbouring axes
SIDES = ("below", "right", "axes-right", "title")
# where a point's label may go: offset (points) of the label's corner from the point, its alignment
LABEL_SPOTS = ((7, 8, "left", "bottom"), (7, -8, "left", "top"), (-7, 8, "right", "bottom"),
               (-7, -8, "right", "top"), (0, 12, "center", "bottom"), (0, -12, "center", "top"),
               (12, 0, "left", "center"), (-12, 0, "right", "center"), (14, 22, "left", "bottom"),
               (-14, 22, "right", "bottom"), (14, -22, "left", "top"), (-14, -22, "right", "top"))
SAME_POINT_PT = 9.0  # labelled points closer than this on the figure get one label

_PLACED = weakref.WeakKeyDictionary()  # artist -> its place of SIDES
_COLUMNS = weakref.WeakKeyDictionary()  # legend below -> its columns
_LABELS = weakref.WeakKeyDictionary()  # axes -> the point labels to place when its figure is arranged


def place(artist, side, columns=1):
    """Mark an artist as outside the axes: a figure legend ``below`` (in ``columns``, fewer where they do not fit
    the figure's width) or ``right`` of the figure's grid, an axes legend at ``axes-right`` (anchored at its
    axes' right edge), the figure's ``title`` (its suptitle)."""
    if side not in SIDES:
        raise ValueError(f"unknown side {side!r}; choose one of {', '.join(SIDES)}")
    _PLACED[artist] = side
    if side == "below":
        _COLUMNS[artist] = columns
    return artist


def _points(fig, value):
    return value * fig.dpi / 72.0


def _text_size(renderer, text, size):
    """(width, height) in pixels of the box of ``text`` at font ``size``, as matplotlib's Text lays it out: a
    line is at least as high as "lp" (its ascender and descender), whatever its characters."""
    width, height = _measured(text, FontProperties(size=size).get_size_in_points(), renderer.dpi)
    return width, max(height, _measured("lp", FontProperties(size=size).get_size_in_points(), renderer.dpi)[1])


@functools.lru_cache(maxsize=4096)
def _measured(text, points, dpi):
    """(width, height) in pixels of a line of the default font: measured once per text, size and resolution in a
    process (the tick labels of one figure recur in the next), by an Agg renderer as the figures' own."""
    width, height, _ = _renderer(dpi).get_text_width_height_descent(
        text, FontProperties(size=points), ismath=text.startswith("$") and text.endswith("$"))
    return width, height


@functools.lru_cache(maxsize=8)
def _renderer(dpi):
    return RendererAgg(1, 1, dpi)


def _tick_labels(axis):
    """The tick labels an axis will draw at its current limits: (location, string) of its locators and
    formatters, and the offset text."""
    low, high = sorted(axis.get_view_interval())
    slack = 1e-9 * max(abs(low), abs(high), 1e-300)
    labels = []
    for locations, formatter in ((axis.get_majorticklocs(), axis.get_major_formatter()),
                                 (axis.get_minorticklocs(), axis.get_minor_formatter())):
        inside = [x for x in locations if low - slack <= x <= high + slack]
        labels += [(x, s) for x, s in zip(inside, formatter.format_ticks(inside)) if s]
    return labels, axis.get_major_formatter().get_offset()


def _tick_space(fig, name):
    """Pixels between the axes' edge and its tick labels: the tick length and the label pad."""
    return _points(fig, rcParams[f"{name}tick.major.size"] + rcParams[f"{name}tick.major.pad"])


def _margins(ax, renderer):
    """(left, right, top, bottom) in pixels that the decorations of ``ax`` take outside its frame; the axis
    labels and the title are put where they go (matplotlib would measure every tick label again for it)."""
    fig = ax.figure
    left = right = top = bottom = offset_top = 0.0
    for axis, name in ((ax.yaxis, "y"), (ax.xaxis, "x")):
        params = axis.get_tick_params(which="major")
        size = params.get("labelsize", rcParams[f"{name}tick.labelsize"])
        sides = ("labelleft", "labelright") if name == "y" else ("labelbottom", "labeltop")
        shown = params.get(sides[0], True) or params.get(sides[1], False)
        labels, offset = _tick_labels(axis) if shown else ([], "")
        measured = [_text_size(renderer, s, size) for _, s in labels]
        # the tick marks stick out of the frame even where their labels are off (the inner axes of a shared x)
        ticks = (max(w if name == "y" else h for w, h in measured) + _tick_space(fig, name)) if measured \
            else _points(fig, rcParams[f"{name}tick.major.size"])
        label = axis.label.get_window_extent(renderer) if axis.label.get_text() else None
        label_pad = _points(fig, axis.labelpad)
        if name == "y":  # the labels left, or right (a colour scale's)
            right_side = params.get("labelright", False) and not params.get("labelleft", True)
            room = ticks + (label.width + label_pad if label is not None else 0.0)
            if right_side:
                axis.set_label_coords(1.0 + (ticks + label_pad) / ax.bbox.width, 0.5)
                right, left = room, 0.0
            else:
                axis.set_label_coords(-(ticks + label_pad) / ax.bbox.width, 0.5)
                left = room
            if offset:
                offset_top = _text_size(renderer, offset, size)[1] + _points(fig, PAD_PT)
        else:
            offset_height = _text_size(renderer, offset, size)[1] if offset else 0.0
            axis.set_label_coords(0.5, -(ticks + offset_height + label_pad) / ax.bbox.height)
            bottom = ticks + offset_height + (label.height + label_pad if label is not None else 0.0)
            # the labels of the ticks at the frame's sides stick out by half their width
            y = ax.get_ylim()[1]
            centres = ax.transData.transform([(x, y) for x, _ in labels])[:, 0] if labels else []
            left = max([left] + [ax.bbox.x0 - (c - w / 2) for c, (w, _) in zip(centres, measured)])
            right = max([right] + [c + w / 2 - ax.bbox.x1 for c, (w, _) in zip(centres, measured)])
    top = offset_top
    if ax.title.get_text():
        pad = _points(fig, rcParams["axes.titlepad"])
        ax.title.set_y(1.0 + offset_top / ax.bbox.height)  # above the y axis' offset text, if it has one
        top = offset_top + ax.title.get_window_extent(renderer).height + pad
    legend = ax.get_legend()
    if legend is not None and _PLACED.get(legend) == "axes-right":
        anchor = legend.get_bbox_to_anchor()
        right = max(right, legend.get_window_extent(renderer).width + max(0.0, anchor.x0 - ax.bbox.x1))
    return left, right, top, bottom


def arrange(fig):
    """Set the margins and spacing of the figure's grid, place its suptitle and outside legends, then the labels
    of points (:func:`label_points`), which need the axes' final scales."""
    renderer = fig.canvas.get_renderer()
    axes = [ax for ax in fig.axes if ax.get_subplotspec() is not None]
    if not axes:
        return
    grid = axes[0].get_subplotspec().get_gridspec()
    for _ in range(2):  # the second pass with the axes' own sizes, which set how many ticks they get
        _arrange_grid(fig, grid, axes, renderer)
    for ax in axes:
        if ax in _LABELS:
            _place_labels(ax, _LABELS.pop(ax), renderer)


def label_points(ax, entries, fontsize=8):
    """Label points of ``ax`` beside them: ``entries`` are (x, y, subject, what, colour), e.g. (0, 1, "robot",
    "start", "tab:blue"). They are placed when the figure is arranged: no label covers another or another
    labelled point, each stays in the frame, and points that fall together on the figure share one label
    (one line per subject: "path start and end", then "robot end")."""
    _LABELS.setdefault(ax, []).extend((float(x), float(y), subject, what, colour, fontsize)
                                      for x, y, subject, what, colour in entries)


def _place_labels(ax, entries, renderer):
    fig = ax.figure
    ax.apply_aspect()  # an equal-aspect axes settles its limits here: the points' pixels follow from them
    pixels = ax.transData.transform([(x, y) for x, y, *_ in entries])
    groups = []  # [the pixel of the first point, [its entries]]
    for entry, pixel in zip(entries, pixels):
        near = next((g for g in groups if np.hypot(*(g[0] - pixel)) < _points(fig, SAME_POINT_PT)), None)
        if near is None:
            groups.append([pixel, [entry]])
        else:
            near[1].append(entry)
    taken = []
    frame = ax.bbox
    for pixel, members in groups:
        lines = {}  # subject -> (whats, colour, fontsize), in order
        for _, _, subject, what, colour, size in members:
            lines.setdefault(subject, ([], colour, size))[0].append(what)
        texts = [(f"{subject} {' and '.join(whats)}", colour, size) for subject, (whats, colour, size) in lines.items()]
        sizes = [_text_size(renderer, text, size) for text, _, size in texts]
        width, height = max(w for w, _ in sizes) + 4, sum(h for _, h in sizes) + 2 * len(sizes)
        others = [p for p, _ in groups if p is not pixel]
        best, best_cost = None, None
        for dx, dy, ha, va in LABEL_SPOTS:
            box = _label_box(fig, pixel, dx, dy, ha, va, width, height)
            cost = (sum(_overlap(box, t) for t in taken) + 10 * sum(_inside(p, box) for p in others)
                    + 10 * (width * height - _overlap(box, frame.extents)))
            if best_cost is None or cost < best_cost:
                best, best_cost = (dx, dy, ha, va, box), cost
            if cost == 0:
                break
        dx, dy, ha, va, box = best
        taken.append(box)
        x, y = ax.transData.inverted().transform(pixel)
        line_pt = [h * 72.0 / fig.dpi + 2 for _, h in sizes]
        from_point = np.cumsum([0.0] + line_pt[:-1])  # each line's distance from the block's side nearest the point
        for (text, colour, size), gap, h in zip(texts, from_point, line_pt):
            shift = {"bottom": gap, "top": -gap, "center": sum(line_pt) / 2 - gap - h / 2}[va]
            ax.annotate(text, (x, y), xytext=(dx, dy + shift), textcoords="offset points", fontsize=size,
                        ha=ha, va=va, color=colour, zorder=13,
                        bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8})


def _label_box(fig, pixel, dx, dy, ha, va, width, height):
    """(x0, y0, x1, y1) in pixels of a label block of ``width`` x ``height`` offset by (dx, dy) points."""
    x = pixel[0] + _points(fig, dx) - {"left": 0.0, "center": width / 2, "right": width}[ha]
    y = pixel[1] + _points(fig, dy) - {"bottom": 0.0, "center": height / 2, "top": height}[va]
    return x, y, x + width, y + height


def _overlap(a, b):
    return max(0.0, min(a[2], b[2]) - max(a[0], b[0])) * max(0.0, min(a[3], b[3]) - max(a[1], b[1]))


def _inside(point, box, slack=4.0):
    return box[0] - slack <= point[0] <= box[2] + slack and box[1] - slack <= point[1] <= box[3] + slack


def _arrange_grid(fig, grid, axes, renderer):
    rows, columns = grid.get_geometry()
    left, right, top, bottom = np.zeros(columns), np.zeros(columns), np.zeros(rows), np.zeros(rows)
    for ax in axes:
        spec = ax.get_subplotspec()
        l, r, t, b = _margins(ax, renderer)
        left[spec.colspan.start] = max(left[spec.colspan.start], l)
        right[spec.colspan.stop - 1] = max(right[spec.colspan.stop - 1], r)
        top[spec.rowspan.start] = max(top[spec.rowspan.start], t)
        bottom[spec.rowspan.stop - 1] = max(bottom[spec.rowspan.stop - 1], b)
    pad = _points(fig, PAD_PT)
    width, height = fig.bbox.width, fig.bbox.height
    legends = {side: [legend for legend in fig.legends if _PLACED.get(legend) == side] for side in ("below", "right")}
    for k, legend in enumerate(legends["below"]):  # fewer columns where its entries are too long for the figure
        while _COLUMNS[legend] > 1 and legend.get_window_extent(renderer).width > width - 2 * _points(fig, PAD_PT):
            legend = legends["below"][k] = _with_columns(fig, legend, _COLUMNS[legend] - 1)
    below = [legend.get_window_extent(renderer).height for legend in legends["below"]]
    beside = [legend.get_window_extent(renderer).width for legend in legends["right"]]
    title = next((text for text, side in _PLACED.items() if side == "title" and text.figure is fig), None)
    if fig.get_suptitle() and title is None:
        raise ValueError("a suptitle must be set with cosim.records.drawing.suptitle, which gives it its place")
    title_height = title.get_window_extent(renderer).height + pad if title is not None else 0.0
    x0 = left[0] + pad
    x1 = width - right[-1] - pad - (max(beside) + pad if beside else 0.0)
    y0 = bottom[-1] + pad + sum(h + pad for h in below)
    y1 = height - top[0] - pad - title_height
    gap_x = max(right[:-1] + left[1:], default=0.0) + pad
    gap_y = max(bottom[:-1] + top[1:], default=0.0) + pad
    axes_width = (x1 - x0 - (columns - 1) * gap_x) / columns
    axes_height = (y1 - y0 - (rows - 1) * gap_y) / rows
    if axes_width <= 0 or axes_height <= 0:
        raise ValueError(f"the figure of {width / fig.dpi:.3g} x {height / fig.dpi:.3g} in is too small for its "
                         "labels and legends: give it a larger size")
    grid.update(left=x0 / width, right=x1 / width, bottom=y0 / height, top=y1 / height,
                wspace=gap_x / axes_width, hspace=gap_y / axes_height)
    for ax in axes:  # GridSpec.update moves the axes of pyplot's figures only
        ax.set_position(ax.get_subplotspec().get_position(fig))
    if title is not None:
        title.set_position((0.5, 1.0 - pad / height))
        title.set_verticalalignment("top")
    y = pad
    for legend, h in zip(reversed(legends["below"]), reversed(below)):
        legend.set_bbox_to_anchor((0.5, y / height), transform=fig.transFigure)
        legend.set_loc("lower center")
        y += h + pad
    for legend in legends["right"]:
        legend.set_bbox_to_anchor(((x1 + right[-1] + pad) / width, y1 / height), transform=fig.transFigure)
        legend.set_loc("upper left")


def _with_columns(fig, legend, columns):
    """The figure legend ``legend`` made again in ``columns`` (matplotlib lays a legend's columns out once)."""
    handles, labels = legend.legend_handles, [text.get_text() for text in legend.texts]
    size = legend.texts[0].get_fontsize() if legend.texts else None
    legend.remove()
    return place(fig.legend(handles, labels, loc="lower center", ncol=columns, fontsize=size), "below", columns)


def _monotonic(x):
    return x.size > 1 and bool(np.all(x[1:] >= x[:-1]))


def decimate(fig):
    """Cut every long line of the figure's axes to the first, last, lowest and highest point of each pixel
    column it crosses (and every point next to a gap, a NaN); lines with markers or steps stay whole."""
    for ax in fig.axes:
        frame = ax.get_window_extent()
        for line in ax.lines:
            x, y = (np.asarray(v, dtype=float) for v in line.get_data(orig=True))
            if (x.size <= 4 * max(frame.width, 1.0) or y.shape != x.shape or line.get_transform() is not ax.transData
                    or line.get_marker() not in ("None", "", " ", None) or line.get_drawstyle() != "default"
                    or not _monotonic(x)):
                continue
            with np.errstate(invalid="ignore", divide="ignore"):  # a log axis' non-positive x: no column
                pixel = ax.transData.transform(np.column_stack([x, np.full(x.size, ax.get_ylim()[1])]))[:, 0]
            keep = pixel_extremes(np.floor(pixel), y, (np.floor(frame.x0) - 1, np.ceil(frame.x1) + 1))
            line.set_data(x[keep], y[keep])


def pixel_extremes(column, y, inside):
    """Indices of the points kept by :func:`decimate`: for each pixel ``column`` (of the points, in the device
    pixels the renderer fills; those outside ``inside`` fall into one column each side) the first, last,
    lowest and highest finite point, and every point that is not finite or is next to one (a gap in the
    line stays a gap)."""
    column = np.clip(column, *inside)
    finite = np.isfinite(y) & np.isfinite(column)
    keep = ~finite
    keep[:-1] |= ~finite[1:]
    keep[1:] |= ~finite[:-1]
    keep[[0, -1]] = True
    index = np.flatnonzero(finite)
    if index.size == 0:
        return keep
    c = column[index]
    starts = np.r_[True, (c[1:] != c[:-1]) | (np.diff(index) > 1)]  # a run: one column, no gap inside
    run = np.cumsum(starts) - 1
    ends = np.r_[starts[1:], True]
    keep[index[starts]] = keep[index[ends]] = True
    by_value = np.lexsort((y[index], run))  # within each run, from its lowest to its highest point
    first_of_run = np.r_[True, run[by_value][1:] != run[by_value][:-1]]
    last_of_run = np.r_[first_of_run[1:], True]
    keep[index[by_value[first_of_run]]] = keep[index[by_value[last_of_run]]] = True
    return keep
