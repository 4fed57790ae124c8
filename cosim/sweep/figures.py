"""The figures of sweep.md, each drawn from the numbers :mod:`.report` read out of sweep.csv (see :mod:`.report`).

A colour scale is an axes of the figure's grid beside the one it belongs to, so that the figure is laid out
like every other of the tool (:mod:`cosim.records.layout`).
"""

import numpy as np

from ..records import drawing

COLOUR_SCALE = 0.045  # width of a colour scale's axes, of its figure's main axes


def histogram(values, name, label, path):
    """Cases per bin of a metric's finite ``values``; on log bins when they span more than two decades
    (millimetres beside metres)."""
    fig, ((ax,),) = drawing.figure(size=(5.5, 3.4))
    bins = min(30, max(5, values.size // 3))
    low, high = values.min(), values.max()
    wide = low > 0 and high / low > 100
    if wide:
        bins = np.geomspace(low, high, bins + 1)
        ax.set_xscale("log")
    ax.hist(values, bins=bins)
    ax.set_xlabel(label + (", log scale" if wide else ""))
    ax.set_ylabel("cases")
    same = " all equal" if low == high else ""
    ax.set_title(f"{name}: {values.size} finished cases{same}", fontsize=10)
    return drawing.save(fig, path)


def start_poses(settled, unsettled, labels, reference, path, length=0.55):
    """One arrow per start pose (x, y, theta, settle time): coloured by the settle time where it settled, red
    where it did not, over the reference path."""
    fig, ((ax, scale),) = drawing.figure(1, 2, size=(8, 6.5), width_ratios=(1, COLOUR_SCALE))
    if reference is not None:
        ax.plot(*reference, color="black", ls=(0, (5, 3)), lw=1.4, label="reference path", zorder=1)
        ax.plot(reference[0][0], reference[1][0], "o", mfc="none", mec="black", ms=9, mew=1.5,
                label="reference start")
    if settled:
        x, y, theta, value = (np.array(column) for column in zip(*settled))
        arrows = ax.quiver(x, y, length * np.cos(theta), length * np.sin(theta), value, cmap="viridis",
                           angles="xy", scale_units="xy", scale=1.0, width=0.006)
        arrows.set_clim(0.0, max(value))
        fig.colorbar(arrows, cax=scale, label="settle time (s): within 1 cm from then on")
    else:
        scale.set_axis_off()
    if unsettled:
        x, y, theta, _ = (np.array(column) for column in zip(*unsettled))
        ax.quiver(x, y, length * np.cos(theta), length * np.sin(theta), color="red", angles="xy", scale_units="xy",
                  scale=1.0, width=0.006, label="never within 1 cm, or did not finish")
    poses = settled + unsettled
    xs = [p[0] for p in poses] + (list(reference[0]) if reference is not None else [])
    ys = [p[1] for p in poses] + (list(reference[1]) if reference is not None else [])
    ax.set_xlim(min(xs) - 1.5 * length, max(xs) + 1.5 * length)
    ax.set_ylim(min(ys) - 1.5 * length, max(ys) + 1.5 * length)
    ax.set_aspect("equal")
    ax.set_anchor("E")  # at equal scale the frame is narrower than its cell: beside its colour scale
    ax.set_xlabel(f"{labels[0]}: start x (m)")
    ax.set_ylabel(f"{labels[1]}: start y (m)")
    ax.set_title("Start poses: arrow = initial heading, colour = settle time")
    if ax.get_legend_handles_labels()[0]:
        drawing.legend_below(fig, [ax])
    return drawing.save(fig, path)


def heatmap(grid, marks, cells, ticks, axis_labels, colour_label, title, path):
    """A heat map of ``grid`` (rows: the second parameter), its ``cells`` written in, cells with a status in
    ``marks`` left blank; ``ticks`` the values of both parameters as text."""
    columns, rows = len(ticks[0]), len(ticks[1])
    fig, ((ax, scale),) = drawing.figure(1, 2, size=(1.2 * columns + 3.0, 0.8 * rows + 2),
                                         width_ratios=(1, COLOUR_SCALE))
    shown = np.ma.masked_where(~np.isfinite(grid) | np.array([[bool(m) for m in row] for row in marks]), grid)
    image = ax.imshow(shown, origin="lower", aspect="auto", cmap="viridis")
    fig.colorbar(image, cax=scale, label=colour_label)
    for i in range(rows):
        for j in range(columns):
            ax.text(j, i, cells[i][j], ha="center", va="center", color="w" if not marks[i][j] else "k", fontsize=8)
    ax.set_xticks(range(columns), ticks[0])
    ax.set_yticks(range(rows), ticks[1])
    ax.set_xlabel(axis_labels[0])
    ax.set_ylabel(axis_labels[1])
    ax.set_title(title, fontsize=9)
    return drawing.save(fig, path)
