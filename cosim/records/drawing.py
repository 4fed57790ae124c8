"""How every figure of the tool is drawn so that it can be read: the shared pieces.

The reference on top in one style (:data:`REFERENCE`), planar paths in a frame fitted to them
at equal scale (:func:`plane_axes`), magnitudes on a log axis so that millimetres show next to
metres (:func:`log_magnitude`), a scale that an initial spike does not set (:func:`robust_limits`,
:func:`mark_off_scale`), curves that coincide at the figure's resolution drawn once and named
together (:func:`coinciding`), intervals of a flag shaded (:func:`shade`), legends outside the
data (:func:`legend_outside`, :func:`legend_below`, :func:`legend_right`). The figures are matplotlib
``Figure`` objects on the Agg canvas, without pyplot (no display, no global figure list, a tenth of a
second less to import); :func:`save` lays them out (:mod:`.layout`) and writes them.
"""

import logging

import numpy as np
from matplotlib import rc_context
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter, LogLocator

from . import layout

log = logging.getLogger(__name__)

# the path to track: black, dashed, above every robot's line (whose colour shows in the gaps)
REFERENCE = {"color": "black", "linestyle": (0, (5, 3)), "linewidth": 1.6, "zorder": 10}
# the limits a signal must stay within
LIMIT = {"color": "tab:red", "linestyle": ":", "linewidth": 1.2, "zorder": 9}
# lines to read a curve against (0 dB, -180 deg): grey dash-dot, under the curves, in no curve's style
GUIDE = {"color": "dimgray", "linestyle": "-.", "linewidth": 1.0, "zorder": 1}
# the colours of runs; black is the reference's, red the limits'
COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan",
           "tab:gray")
RESOLUTION = 0.002  # curves closer than this fraction of the plotted range are one line on the figure
FAR = 5.0  # a limit line farther out than this many times the values' scale is named off scale, not drawn
DPI = 100


# matplotlib settings of every figure: titles where :mod:`.layout` puts them (at the top of their axes, above
# an offset text), not moved at draw time after measuring every tick label again
STYLE = {"axes.titley": 1.0}
# PNG's zlib level: 1 writes a figure in a third of the time of the default 6, the file a third larger, the
# pixels the same
PNG_COMPRESSION = 1


def new_figure(size):
    """An empty figure of ``size`` (inches) on the Agg canvas."""
    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig


def figure(rows=1, columns=1, size=(9.0, 3.4), **kwargs):
    """A figure of rows x columns axes in one grid (``kwargs`` as for ``Figure.subplots``: sharex,
    width_ratios, ...), whose margins :func:`save` fits to its labels and legends (:func:`.layout.arrange`)."""
    fig = new_figure(size)
    with rc_context(STYLE):
        return fig, fig.subplots(rows, columns, squeeze=False, **kwargs)


def suptitle(fig, text, **kwargs):
    """The title of the whole figure, above its grid."""
    return layout.place(fig.suptitle(text, **kwargs), "title")


def save(fig, path):
    """Lay ``fig`` out, cut its long lines to its pixels (:func:`.layout.decimate`) and write it as PNG;
    returns ``path``."""
    layout.arrange(fig)
    layout.decimate(fig)
    fig.savefig(path, dpi=DPI, pil_kwargs={"compress_level": PNG_COMPRESSION})
    log.debug("wrote %s", path)
    return path


def legend_outside(ax, **kwargs):
    """The axes' legend to the right of it, in readable type."""
    return layout.place(ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8,
                                  **kwargs), "axes-right")


def legend_right(fig, handles, labels, **kwargs):
    """One legend for the figure, right of its grid, top-aligned."""
    return layout.place(fig.legend(handles, labels, loc="upper left", fontsize=8, **kwargs), "right")


def fmt(value):
    """A number for a label: 3 significant digits."""
    return f"{value:.3g}"


def amount(value, unit):
    """A value with its unit for a label; metres below 10 cm in millimetres."""
    if unit == "m" and abs(value) < 0.1:
        return f"{fmt(1e3 * value)} mm"
    return f"{fmt(value)} {unit}"


def coinciding(curves, resolution=RESOLUTION):
    """Group curves that are one line at the figure's resolution.

    Parameters
    ----------
    curves : dict
        Label -> array (a 1-D signal, or 2-D with one row per coordinate, as x and y of a path).
    resolution : float
        Curves whose largest difference is at most this fraction of the range of all curves
        coincide.

    Returns
    -------
    list of (list of labels, float)
        Groups in the order of their first label, each with the largest difference between its
        first curve and the others (0 when identical).
    """
    arrays = {label: np.atleast_2d(np.asarray(values, dtype=float)) for label, values in curves.items()}
    finite = np.concatenate([a[np.isfinite(a)] for a in arrays.values()] or [np.zeros(1)])
    spans = [np.ptp(a[i][np.isfinite(a[i])]) if np.isfinite(a[i]).any() else 0.0
             for a in arrays.values() for i in range(a.shape[0])]
    tolerance = resolution * max(max(spans, default=0.0), np.abs(finite).max() * 1e-9, 1e-300)
    groups = []
    for label, a in arrays.items():
        for members in groups:
            first = arrays[members[0][0]]
            if first.shape == a.shape:
                difference = np.nanmax(np.abs(first - a)) if a.size else 0.0
                if difference <= tolerance:
                    members[0].append(label)
                    members[1] = max(members[1], float(difference))
                    break
        else:
            groups.append([[label], 0.0])
    return [(labels, difference) for labels, difference in groups]


def widths(groups, thinnest=1.2, step=0.5):
    """Line widths of overlaid groups, the first the broadest: where curves overlap, each stays visible."""
    return [thinnest + step * (len(groups) - 1 - k) for k in range(len(groups))]


def group_label(labels, difference, unit):
    """Legend text of a group from :func:`coinciding`."""
    if len(labels) == 1:
        return labels[0]
    how = "identical" if difference == 0.0 else f"coincide, within {amount(difference, unit)}"
    return f"{', '.join(labels)} ({how})"


def plane_axes(paths, title, width=7.5, longest=6.0, shortest=1.6):
    """A figure whose axes are fitted to ``paths`` (arrays of x and y, m) at equal scale, and where its
    legend goes ("right" for a wide path, "below" otherwise; see :func:`plane_legend`).

    The figure takes the shape of the paths' bounding box, so an 18 m x 3 m path fills a wide,
    low frame instead of a thin strip across a square one; only a path narrower than
    ``shortest``/``longest`` widens its short side.
    """
    xs = np.concatenate([np.asarray(x, dtype=float) for x, _ in paths])
    ys = np.concatenate([np.asarray(y, dtype=float) for _, y in paths])
    pad = 0.05 * max(np.ptp(xs), np.ptp(ys), 1e-3)
    ratio = (np.ptp(ys) + 2 * pad) / (np.ptp(xs) + 2 * pad)
    w, h = (min(width, longest / ratio), min(max(width * ratio, shortest), longest)) if ratio <= 1 else \
        (min(max(longest / ratio, shortest), width), longest)
    legend = "right" if ratio < 0.5 else "below"
    fig = new_figure((w + 0.9 + 2.6 * (legend == "right"), h + 0.8 + 0.8 * (legend == "below")))
    with rc_context(STYLE):
        ax = fig.add_subplot()
    ax.set(xlabel="x (m)", ylabel="y (m)", title=title)
    ax.margins(pad / max(np.ptp(xs), pad), pad / max(np.ptp(ys), pad))
    ax.set_aspect("equal", adjustable="datalim")  # the limits, not the box, give way: the frame keeps its shape
    ax.grid(True, alpha=0.3)
    return fig, ax, legend


def plane_legend(fig, handles, where):
    """The legend of a figure of :func:`plane_axes`: right of a wide path, below the others."""
    if where == "right":
        return legend_right(fig, handles, [h.get_label() for h in handles])
    return layout.place(fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8), "below", columns=3)


def mark_ends(ax, x, y, colour, hollow=False, zorder=11):
    """A circle at the start of a path and a square at its end (labelled with :func:`.layout.label_points`).
    ``hollow`` markers (the path's, on top) let a robot's filled marker at the same place show through."""
    face, edge = ("none", colour) if hollow else (colour, "white")
    for k, marker in ((0, "o"), (-1, "s")):
        ax.plot(x[k], y[k], marker, ms=9 if hollow else 7, mfc=face, mec=edge, mew=1.5 if hollow else 1.0,
                zorder=zorder)


def end_marker_handles(colour="dimgray"):
    """Legend entries of the start and end markers of :func:`mark_ends`."""
    return [Line2D([], [], ls="none", marker="o", ms=7, mfc=colour, mec="white", label="start"),
            Line2D([], [], ls="none", marker="s", ms=7, mfc=colour, mec="white", label="end")]


def log_magnitude(ax, t, values, label, **style):
    """|values| on a log axis; exact zeros (a start on the path) are left out rather than drawn at -inf."""
    magnitude = np.abs(np.asarray(values, dtype=float))
    ax.plot(t, np.where(magnitude > 0, magnitude, np.nan), label=label, **style)
    log_axis(ax.yaxis)
    return magnitude


def log_axis(axis):
    """A log scale labelled 1e-05, 0.001, ..., 10 at the decades: plain text, which renders several times
    faster than matplotlib's default mathtext labels."""
    axis.axes.set_yscale("log") if axis.axis_name == "y" else axis.axes.set_xscale("log")
    axis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))

    def minor(value, _):
        """2 and 5 of each decade, when the axis spans less than two decades (else the decades suffice)."""
        low, high = sorted(axis.get_view_interval())
        mantissa = round(value / 10.0 ** np.floor(np.log10(value)), 6)
        return f"{value:g}" if low > 0 and high / low < 100 and mantissa in (2.0, 5.0) else ""

    axis.set_minor_formatter(FuncFormatter(minor))
    axis.set_minor_locator(_MinorWhenNarrow(subs=np.arange(2, 10)))


class _MinorWhenNarrow(LogLocator):
    """Minor ticks of a log axis only when it spans less than two decades: over more, the decades are
    read well enough, and matplotlib's many minor ticks cost more time than the rest of the figure."""

    def __call__(self):
        low, high = sorted(self.axis.get_view_interval())
        return super().__call__() if low > 0 and high / low < 100 else []


def log_limits(ax, magnitudes, decades=6):
    """Bottom of a log axis: the smallest late value shown, but at most ``decades`` below the peak."""
    values = np.concatenate([np.asarray(m, dtype=float).ravel() for m in magnitudes])
    positive = values[np.isfinite(values) & (values > 0)]
    if positive.size == 0:
        return
    top = positive.max()
    bottom = max(np.quantile(positive, 0.01) / 2, top * 10.0 ** -decades)
    ax.set_ylim(bottom, top * 2)


def robust_limits(arrays, floor=0.0, quantile=0.99, pad=1.15, keep_inside=None):
    """Symmetric limits +-L that the bulk of the samples sets, not a short spike.

    L is ``pad`` times the ``quantile`` of |value| over every array, at least ``floor`` (e.g.
    1.5 times a limit line, so that it sits inside the frame where the values come near it) and never more
    than the peak; but at least 1.1 ``keep_inside`` (a limit line that must be in the frame) unless that
    lies beyond :data:`FAR` times L, where it would flatten the values.
    """
    values = np.abs(np.concatenate([np.asarray(a, dtype=float).ravel() for a in arrays]))
    values = values[np.isfinite(values)]
    if values.size == 0:
        return -1.0, 1.0
    peak = values.max()
    bound = min(max(pad * np.quantile(values, quantile), floor), pad * peak) or 1.0
    if keep_inside is not None and bound < 1.1 * keep_inside <= FAR * bound:
        bound = 1.1 * keep_inside
    return -bound, bound


def mark_off_scale(ax, t, values, label, colour, unit, limits, x_name="t", x_unit="s"):
    """Clip ``values`` to ``limits``: on each side the values leave the frame, a triangle at the edge where the
    farthest of them is, and that value in the legend. Returns whether any was."""
    lo, hi = limits
    values, t = np.asarray(values, dtype=float), np.asarray(t, dtype=float)
    marked = False
    for beyond, edge, marker, word in ((values - hi, hi, "^", "peak"), (lo - values, lo, "v", "down to")):
        if not (beyond > 0).any():
            continue
        k = int(np.nanargmax(beyond))
        ax.plot(t[k], edge, marker, ms=8, color=colour, clip_on=False, zorder=12,
                label=f"{label}: off scale, {word} {fmt(values[k])} {unit} at {x_name} = {fmt(t[k])} {x_unit}")
        marked = True
    return marked


def startup_window(t, flag, fraction=0.1):
    """End of the start-up shown in a zoom panel: past the last sample where ``flag`` holds (e.g. the
    torque saturated), at least ``fraction`` of the run; None when that is most of the run anyway."""
    t = np.asarray(t, dtype=float)
    flagged = t[np.asarray(flag, dtype=bool)]
    duration = t[-1] - t[0]
    span = max(fraction * duration, 1.5 * (flagged.max() - t[0]) if flagged.size else 0.0)
    decade = 10.0 ** np.floor(np.log10(span))
    span = np.ceil(span / decade) * decade  # a round number of seconds: 7 s, not 6.99 s
    return t[0] + span if span < 0.5 * duration else None


def fit_y(ax, start, end, pad=0.05):
    """y limits of ``ax`` fitted to the curves over start <= x <= end (a zoom; limit lines stay in view)."""
    values = []
    for line in ax.lines:
        x, y = (np.asarray(v, dtype=float) for v in line.get_data())
        if x.size > 2:
            values.append(y[(x >= start) & (x <= end) & np.isfinite(y)])
        elif line.get_transform() is not ax.transData and np.isfinite(y).all():
            values.append(y)  # an axhline: its y is in data units
    values = np.concatenate(values) if values else np.zeros(0)
    if ax.get_yscale() == "log":
        values = values[values > 0]
        if values.size:
            ax.set_ylim(values.min() / 1.5, values.max() * 1.5)
    elif values.size:
        span = max(np.ptp(values), 1e-12)
        ax.set_ylim(values.min() - pad * span, values.max() + pad * span)


def legend_below(fig, axes, ncol=3):
    """One legend for all ``axes`` under the figure, each label once."""
    entries = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, handle)
    return layout.place(fig.legend(entries.values(), entries.keys(), loc="lower center", ncol=ncol, fontsize=8),
                        "below", columns=ncol)


def shade(ax, t, mask, label, colour="tab:red", alpha=0.12):
    """Shade the intervals where ``mask`` holds (one artist, however many intervals)."""
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        return None
    return ax.fill_between(t, 0, 1, where=mask, step="post", transform=ax.get_xaxis_transform(), color=colour,
                           alpha=alpha, lw=0, label=label)
