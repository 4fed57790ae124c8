"""sweep.md: what a sweep found, from its sweep.csv alone.

Sections: the counts per status and the success rate; the distribution of each metric over
the finished cases (``ok`` and ``failed``) with a histogram PNG per metric; the worst cases
(cases that did not finish first, then the finished ones by the report metric, largest first);
for a sweep over start poses (``plant.initial.x``, ``.y`` and ``.theta`` all varied) the region of
attraction, one arrow per start pose coloured by its settle time; and for two grid parameters a heat
map of the report metric. When the sweep varies more than
those two, each cell shows the worst (largest) value over the cases that share it, and a cell
with a case that did not finish shows that case's status instead of a number.

The figures are drawn by :mod:`.figures` from the numbers this module reads out of sweep.csv, through a
painter (:mod:`cosim.records.painter`): the sweep starts it before its cases, so that its processes have
imported matplotlib when the cases are done, and this process never loads it.
"""

FIGURES = f"{__package__}.figures"

import logging
import math
from pathlib import Path

import numpy as np

from ..records.painter import Painter
from .spec import STATUSES, metric_names
from .table import format_value, read_rows

log = logging.getLogger(__name__)

FINISHED = ("ok", "failed")
ERROR_TEXT = 160  # characters of an error shown in the worst-case table


def write(out, spec, scenario_name, reference=None, painter=None):
    """Write ``out/sweep.md`` and its figures from ``out/sweep.csv``; returns the path of sweep.md.

    Parameters
    ----------
    out : path
        The sweep's folder.
    spec : cosim.Spec
    scenario_name : str
    reference : (array, array), optional
        x and y (m) of the reference path every case tracks (:func:`reference_path`), drawn under
        the start poses.
    painter : cosim.records.painter.Painter, optional
        Who draws the figures; default this process, one after the other.
    """
    out = Path(out)
    painter = painter or Painter(workers=1)
    rows, _ = read_rows(out / "sweep.csv")
    figures = out / "figures"
    figures.mkdir(exist_ok=True)
    labels = [p.label for p in spec.parameters]
    metric = spec.report["metric"]
    counts = {s: sum(r["status"] == s for r in rows) for s in STATUSES}
    total = len(rows)
    lines = [f"# Sweep `{spec.name}` on `{scenario_name}`", ""]
    if spec.description:
        lines += [spec.description, ""]
    lines += [f"{total} cases; parameters: {', '.join(f'`{p}`' for p in _parameter_text(spec))}.", ""]
    if spec.seed is not None:
        lines += [f"{spec.samples} draws per grid point, seed {spec.seed}.", ""]
    ok_rate = counts["ok"] / total if total else math.nan
    lines += [f"**Success rate: {counts['ok']}/{total} = {100 * ok_rate:.1f} %** "
              f"(ok: ran to the stop time with {_criteria(spec)}).", "",
              "| status | cases |", "|---|---|"]
    lines += [f"| {s} | {n} |" for s, n in counts.items()]
    lines += [""]

    finished = [r for r in rows if r["status"] in FINISHED]
    lines += ["## Metric distributions", "",
              f"Over the {len(finished)} finished cases (ok and failed).", "",
              "| metric | min | median | 90 % | max | not finite | histogram |", "|---|---|---|---|---|---|---|"]
    for name in metric_names():
        values = np.array([float(r[name]) for r in finished if r[name] != ""])
        finite = values[np.isfinite(values)]
        path = figures / f"hist_{name}.png" if finite.size else None
        if path is not None:
            painter.draw(f"{FIGURES}:histogram", finite, name, metric_label(name), path)
        if finite.size:
            q = np.quantile(finite, [0.0, 0.5, 0.9, 1.0])
            cells = " | ".join(f"{v:.4g}" for v in q)
        else:
            cells = " | ".join(["-"] * 4)
        link = f"[png](figures/{path.name})" if path else ""
        lines.append(f"| `{name}` | {cells} | {values.size - finite.size} | {link} |")
    lines += ["", "A metric that is not finite is `settle_time_1cm_s` of a case that never settled within 1 cm.", ""]

    lines += [f"## Worst cases by `{metric}`", ""]
    worst = _worst(rows, metric)[:spec.report["worst"]]
    lines += ["| case | " + " | ".join(labels) + f" | status | {metric} | error |",
              "|" + "---|" * (len(labels) + 4)]
    for r in worst:
        error = r["error"] if len(r["error"]) <= ERROR_TEXT else r["error"][:ERROR_TEXT] + "..."
        lines.append(f"| {r['index']} | " + " | ".join(_short(r[p]) for p in labels)
                     + f" | {r['status']} | {_short(r[metric])} | {error.replace('|', '/')} |")
    lines += [""]

    pose_labels = _start_pose_labels(spec)
    if pose_labels is not None:
        lines += _start_pose_arrows(rows, pose_labels, figures, reference, painter)
    axes = _heatmap_axes(spec)
    if axes is not None:
        lines += _heatmap(rows, spec, axes, metric, figures, painter)
    painter.finish()
    path = out / "sweep.md"
    path.write_text("\n".join(lines) + "\n")
    log.info("wrote %s", path)
    return path


def _parameter_text(spec):
    for p in spec.parameters:
        how = f"{len(p.values)} values" if p.values is not None else p.distribution[0]
        scale = ", x scenario value" if p.scale else ""
        targets = "" if p.targets == (p.label,) else f" -> {', '.join(p.targets)}"
        yield f"{p.label}{targets} ({how}{scale})"


def _criteria(spec):
    return " and ".join(f"`{m}` <= {b:g}" for m, b in spec.success.items()) or "no further criterion"


def _short(text):
    try:
        return f"{float(text):.4g}"
    except ValueError:
        return text


UNITS = (("_Nms", "N m s"), ("_Nm", "N m"), ("_radps", "rad/s"), ("_mps", "m/s"), ("_rad", "rad"), ("_m", "m"),
         ("_s", "s"), ("_fraction", "of the run"))


def metric_label(name):
    """A metric's name with its unit, read from the name's suffix (``pos_err_late_max_m`` is in m)."""
    unit = next((u for suffix, u in UNITS if name.endswith(suffix)), None)
    return f"{name} ({unit})" if unit else name


def parameter_label(parameter):
    """A sweep parameter's label with the unit of what it sets (a scale factor has none)."""
    from wmr_ismc.controller import parameters as controller_parameters
    from wmr_ismc.plant import parameters as plant_parameters

    if parameter.scale:
        return f"{parameter.label} (x the scenario's value)"
    section, _, name = parameter.targets[0].partition(".")
    table = {"controller": controller_parameters, "plant": plant_parameters}.get(section)
    row = next((p for p in table.PARAMETERS if p.name == name), None) if table else None
    unit = "s" if parameter.targets[0] in ("step", "stop_time") else (row.unit if row else "")
    return f"{parameter.label} ({unit})" if unit and unit != "1" else parameter.label


def _worst(rows, metric):
    """Cases that diverged or raised first (by index), then finished cases by ``metric``, largest first."""
    broken = [r for r in rows if r["status"] in ("diverged", "error")]

    def key(r):
        value = float(r[metric]) if r[metric] != "" else math.inf
        return -value if not math.isnan(value) else -math.inf

    finished = sorted((r for r in rows if r["status"] in FINISHED), key=key)
    return broken + finished


START_POSE_TARGETS = ("plant.initial.x", "plant.initial.y", "plant.initial.theta")


def _start_pose_labels(spec):
    """Labels of the parameters that set x0, y0 and theta0, if the sweep varies all three."""
    labels = []
    for target in START_POSE_TARGETS:
        found = [p.label for p in spec.parameters if target in p.targets]
        if not found:
            return None
        labels.append(found[0])
    return labels


def reference_path(cases, samples=2000):
    """x and y (m) of the reference every case tracks over its run, or None if the cases' references differ."""
    from wmr_ismc.controller import trajectories

    def key(case):
        return sorted((k, v) for k, v in case.scenario.controller.items() if k.startswith("trajectory."))

    if not cases or any(key(c) != key(cases[0]) for c in cases):
        return None
    sc = cases[0].scenario
    trajectory = trajectories.from_parameters(sc.controller)
    end = min(max(c.scenario.stop_time for c in cases), getattr(trajectory, "t_end", np.inf))
    points = [trajectory.sample(t)[:2] for t in np.linspace(0.0, end, samples)]
    return tuple(np.array(column) for column in zip(*points))


def _start_pose_arrows(rows, labels, figures, reference, painter):
    """One arrow per start pose, at (x0, y0) along theta0, coloured by settle_time_1cm_s, over the reference
    path: Markdown, and the PNG asked of ``painter``."""
    settled, unsettled = [], []
    for r in rows:
        x, y, theta = (float(r[label]) for label in labels)
        value = float(r["settle_time_1cm_s"]) if r["status"] in FINISHED and r["settle_time_1cm_s"] != "" else math.nan
        (settled if math.isfinite(value) else unsettled).append((x, y, theta, value))
    path = figures / "start_poses.png"
    painter.draw(f"{FIGURES}:start_poses", settled, unsettled, labels, reference, path)
    values = sorted(v for *_, v in settled)
    summary = (f"Within 1 cm by the stop time: {len(settled)}/{len(rows)}; settle time median "
               f"{np.median(values):.2f} s, worst {values[-1]:.2f} s" if values else f"Settled: 0/{len(rows)}")
    text = (f"One arrow per start pose at (x0, y0) along its initial heading, coloured by `settle_time_1cm_s`; "
            f"red: never within 1 cm by the stop time, or the case did not finish. {summary}.")
    return ["## Region of attraction", "", text, "", f"![start poses](figures/{path.name})", ""]


def _heatmap_axes(spec):
    if spec.report["heatmap"] is not None:
        return spec.report["heatmap"]
    grid = [p.label for p in spec.parameters if p.values is not None and len(p.values) > 1]
    return grid if len(grid) == 2 else None


def _heatmap(rows, spec, axes, metric, figures, painter):
    """A heat map of the worst ``metric`` per cell of two grid parameters: Markdown lines, and the PNG asked of
    ``painter``."""
    by_label = {p.label: p for p in spec.parameters}
    xs, ys = (by_label[a].values for a in axes)
    keys = [[format_value(v) for v in values] for values in (xs, ys)]
    grid = np.full((len(ys), len(xs)), -np.inf)
    marks = [["" for _ in xs] for _ in ys]
    for r in rows:
        i, j = keys[1].index(r[axes[1]]), keys[0].index(r[axes[0]])
        if r["status"] in FINISHED and r[metric] != "":
            value = float(r[metric])
            grid[i, j] = max(grid[i, j], value if not math.isnan(value) else np.inf)
        elif not marks[i][j]:
            marks[i][j] = r["status"]  # the first unfinished status decides the cell's label
    others = [p.label for p in spec.parameters if p.label not in axes and (p.values is None or len(p.values) > 1)]
    over = f", worst over {', '.join(others)}" if others else ""

    def cell(i, j):
        if marks[i][j]:
            return marks[i][j]
        return f"{grid[i, j]:.3g}" if np.isfinite(grid[i, j]) else ("never" if grid[i, j] > 0 else "-")

    cells = [[cell(i, j) for j in range(len(xs))] for i in range(len(ys))]
    path = figures / f"heatmap_{axes[0]}_{axes[1]}.png"
    painter.draw(f"{FIGURES}:heatmap", grid, marks, cells, [[_short(k) for k in ks] for ks in keys],
                 [parameter_label(by_label[a]) for a in axes], metric_label(metric), f"{metric}{over}", path)
    lines = [f"## `{metric}` over `{axes[0]}` and `{axes[1]}`", "",
             f"Largest value per cell{over}; a status instead of a number: a case of the cell did not finish.", "",
             f"![heat map](figures/{path.name})", "",
             f"| {axes[1]} \\ {axes[0]} | " + " | ".join(_short(k) for k in keys[0]) + " |",
             "|" + "---|" * (len(xs) + 1)]
    for i in reversed(range(len(ys))):
        lines.append(f"| {_short(keys[1][i])} | " + " | ".join(cells[i]) + " |")
    return lines + [""]
