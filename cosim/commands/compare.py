"""``wmr-cosim compare``: the paper's comparisons in one go.

The runs of :data:`VARIANTS` on one scenario through the same engine, each into its own subfolder
(results.csv, summary.json); the overlays and ``comparison.md`` go into the output folder. Beside the
scenario's controller without the auxiliary anti-saturation system, without the disturbance observer
and the Kanayama + computed-torque baseline, they put side by side the default law with the gains a
scenario without gains gets (``damped``, the closed-form choice for its reference), the printed law
with the paper's gains (``printed``) and the default law with the gains the scenario sets for it
(``tuned-damped``, by ``wmr-cosim tune``). A variant is a name, a description and the controller
parameters it sets on top of the scenario's (a dict, or a function of the scenario returning one); the
table, the n/a cells and the notes on variants that coincide follow from the runs, whatever the
variants are.
"""

import dataclasses
import logging
from pathlib import Path

import numpy as np

from wmr_ismc.controller.parameters import LAW_GAINS

from ..config import reference
from ..config import scenario as scenarios
from ..engine.runners import ENGINES, FMU_DIR
from ..records import csv_file as results
from ..records import metrics, painter, run_figures
from . import common
from . import run as run_command

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class Variant:
    """One run of the comparison."""

    name: str
    description: str
    controller: object = dataclasses.field(default_factory=dict)  # dict, or function(Scenario) -> dict

    def overrides(self, base):
        """The controller parameters this variant sets on scenario ``base``."""
        return dict(self.controller(base) if callable(self.controller) else self.controller)


PAPER_GAINS = {"paper.k1": 0.9, "paper.k2": 5.0 / 3.0, "paper.k3": 1.4}


def chosen_damped(base):
    """The damped law with the gains a scenario without gains gets: the closed-form choice for its reference."""
    chosen = reference.chosen_gains({**base.controller, "law": "damped"}, base.stop_time, given=())
    return {"law": "damped", **{name: chosen[name] for name in LAW_GAINS["damped"] if name in chosen}}


VARIANTS = (
    Variant("full", "the scenario's own law and gains, observer and auxiliary system on"),
    Variant("no-aux", "the same without the auxiliary anti-saturation system (35)-(36)", {"switch.aux": False}),
    Variant("no-observer", "the same without the disturbance observer (33); its estimate stays 0",
            {"switch.observer": False}),
    Variant("baseline", "Kanayama's kinematic law with a computed-torque velocity loop: no observer, no auxiliary "
                        "system", {"law": "baseline"}),
    Variant("damped", "the default law (damped: pole-placed filter rates and velocity loop, a speed estimate, "
                      "hysteresis heading, speed limiter) with the gains a scenario without gains gets: the "
                      "closed-form choice for this reference (controller/gains.py)", chosen_damped),
    Variant("printed", "the printed law with the paper's gains k1 = 0.9, k2 = 5/3 (0.2 printed), k3 = 1.4",
            {"law": "paper", **PAPER_GAINS}),
    Variant("tuned-damped", "the default law with the gains the scenario sets for it (chosen by wmr-cosim tune; "
                            "the closed-form choice where it sets none)", {"law": "damped"}),
)


def _has_observer(summary):
    return bool(summary["observer"]) and summary["controller"] != "baseline"


@dataclasses.dataclass(frozen=True)
class Column:
    """A column of comparison.md: a summary key, its title, a scale to the shown unit, when it applies."""

    key: str
    title: str
    scale: float = 1.0
    applies: object = None  # function(summary) -> bool; None: always
    absent: str = ""  # why it does not apply, for the note under the table


# the columns of docs/results.md's table first, then the rest of summary.json's torque and observer metrics
COLUMNS = (
    Column("pos_err_late_max_m", "late position error (mm)", 1e3),
    Column("heading_err_late_max_rad", "late heading error (rad)"),
    Column("settle_time_1cm_s", "settled < 1 cm (s)"),
    Column("v_abs_max_mps", "max \\|v\\| (m/s)"),
    Column("tau_excess_integral_Nms", "torque excess (N m s)"),
    Column("pos_err_final_m", "final position error (mm)", 1e3),
    Column("tau_commanded_abs_max_Nm", "max \\|tau commanded\\| (N m)"),
    Column("tau_applied_abs_max_Nm", "max \\|tau applied\\| (N m)"),
    Column("saturated_time_fraction", "saturated time fraction"),
    Column("observer_err_late_max_Nm", "late observer error (N m)", applies=_has_observer,
           absent="the variant has no disturbance observer"),
)


def compare(scenario="paper-circle", out=None, stop=None, step=None, engine="fmpy", fmu_dir=FMU_DIR,
            override_constraints=False, runtime="native", fmi=2, variants=VARIANTS, progress=False):
    """Run the variants on a scenario; write overlays and comparison.md into the output folder.

    Parameters
    ----------
    scenario : str
        Built-in name or TOML file.
    out : path, optional
        Default ``results/<scenario>-comparison``.
    stop, step : float, optional
        Override the scenario's stop time and step (s).
    engine : {'fmpy', 'libcosim', 'inprocess'}
    fmu_dir : path
    override_constraints : bool
        Passed on to each run.
    runtime : {'native', 'python'}
        The FMUs, as for :func:`cosim.commands.run.run`.
    fmi : {2, 3}
        Their FMI version, as for :func:`cosim.commands.run.run`.
    variants : sequence of Variant
    progress : bool
        A progress bar per run (on a terminal).

    Returns
    -------
    dict
        Variant name -> summary.
    """
    base = scenarios.load(scenario) if not isinstance(scenario, scenarios.Scenario) else scenario
    out = Path(out) if out is not None else Path("results") / f"{base.name}-comparison"
    out.mkdir(parents=True, exist_ok=True)
    summaries, runs, settings = {}, {}, {}
    with painter.Painter() as figures:  # its first process imports matplotlib while the variants run
        for variant in variants:
            overrides = variant.overrides(base)
            chosen = base.replace(controller=overrides)
            settings[variant.name] = (overrides, chosen.controller)
            summaries[variant.name] = run_command.run(
                scenario=chosen, stop=stop, step=step, engine=engine, out=out / variant.name, fmu_dir=fmu_dir,
                override_constraints=override_constraints, plot=False, runtime=runtime, fmi=fmi, progress=progress,
                observer=chosen.controller["switch.observer"], aux=chosen.controller["switch.aux"])
            runs[variant.name] = results.read(out / variant.name / "results.csv")
        run_figures.plot_comparison(runs, out, tau_max=base.plant["limit.tau_max"], painter=figures)
    (out / "comparison.md").write_text(report(summaries, variants, runs, settings))
    log.info("wrote the comparison of %s into %s", ", ".join(v.name for v in variants), out)
    return summaries


def table(summaries):
    """The Markdown table of the metrics, one row per variant; n/a where a metric does not apply."""
    lines = ["| variant | " + " | ".join(c.title for c in COLUMNS) + " |", "|---" * (len(COLUMNS) + 1) + "|"]
    for name, summary in summaries.items():
        cells = [_cell(summary.get(c.key), c) if c.applies is None or c.applies(summary) else "n/a" for c in COLUMNS]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _fmus(summary):
    """', native FMUs (FMI 3.0)' for a run through FMUs (summary.json's runtime and fmi), '' in process."""
    if not summary.get("runtime"):
        return ""
    return f", {summary['runtime']} FMUs (FMI {summary.get('fmi', 2)}.0)"


def report(summaries, variants, runs, settings):
    """comparison.md: the table, what n/a means, what each variant is, and why variants coincide."""
    first = next(iter(summaries.values()))
    lines = [f"# Comparison on `{first['scenario']}`", "",
             f"Engine {first['engine']}{_fmus(first)}, "
             f"step {first['step_s']:g} s, stop {first['stop_time_s']:g} s. Late = the last quarter of the run; "
             f"settled = within {100 * metrics.SETTLE_BAND:g} cm from then on; torque excess = the integral of "
             "\\|tau commanded - tau applied\\|. Definitions: `cosim/records/metrics.py`.", "", table(summaries), ""]
    for column in COLUMNS:
        missing = [name for name, s in summaries.items() if column.applies is not None and not column.applies(s)]
        if missing:
            lines += [f"n/a in *{column.title}*: {column.absent} ({', '.join(f'`{m}`' for m in missing)}).", ""]
    lines += ["## The variants", ""]
    for variant in variants:
        lines.append(f"- `{variant.name}`: {variant.description} ({_settings(settings[variant.name][1])}).")
    notes = _coinciding(runs, settings, first["scenario"])
    if notes:
        lines += ["", "## Variants that coincide", "", *notes]
    return "\n".join(lines) + "\n"


def _settings(p):
    """The law, gains and switches a variant ran with."""
    if p["law"] == "baseline":
        return f"law baseline, k_x = {p['baseline.k_x']:.4g}, k_y = {p['baseline.k_y']:.4g}, " \
               f"k_theta = {p['baseline.k_theta']:.4g}, k_p = {p['baseline.k_p']:.4g}"
    on = {True: "on", False: "off"}
    gains = ", ".join(f"{name.split('.')[1]} = {p[name]:.4g}" for name in LAW_GAINS[p["law"]])
    return (f"law {p['law']}, {gains}, "
            f"observer {on[p['switch.observer']]}, auxiliary system {on[p['switch.aux']]}")


def _coinciding(runs, settings, scenario_name):
    """A sentence per pair of variants whose recorded runs are identical, saying why.

    ``settings``: variant name -> (the parameters it sets, the controller parameters it ran with).
    """
    names = list(runs)
    notes, placed = [], set()
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            if b in placed or not _same_rows(runs[a], runs[b]):
                continue
            placed.add(b)
            (set_a, ran_a), (set_b, ran_b) = settings[a], settings[b]
            differ = sorted(k for k in ran_a if ran_a[k] != ran_b[k])
            if not differ:
                what = "; ".join(f"`{name}` sets {_text(sets)}" for name, sets in ((a, set_a), (b, set_b)) if sets)
                why = (f"on `{scenario_name}` they are the same controller, every controller parameter equal "
                       f"({what or 'neither sets anything'}, which the scenario already has)")
            else:
                why = (f"their controllers differ only in {', '.join(f'`{k}`' for k in differ)}, which made no "
                       f"difference on `{scenario_name}`")
            notes.append(f"- `{a}` and `{b}` ran identically (every recorded column equal): {why}.")
    return notes


def _text(parameters):
    return ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in parameters.items())


def _same_rows(x, y):
    return x.shape == y.shape and all(np.array_equal(x[name], y[name], equal_nan=True) for name in x.dtype.names)


def _cell(value, column):
    if value is None:
        return "never" if column.key == "settle_time_1cm_s" else "-"
    if isinstance(value, float) and value != value:
        return "never"  # a NaN settling time: the run never settled
    return f"{column.scale * value:.4g}" if isinstance(value, float) else str(value)


def register(subparsers):
    p = subparsers.add_parser(
        "compare", help="the controller variants side by side: " + ", ".join(v.name for v in VARIANTS),
        description="Run the variants of the controller on one scenario through the same engine, each into its "
                    "own folder, and write the overlays (cmp_*.png) and comparison.md. The variants:\n"
                    + "\n".join(f"  {v.name}: {v.description}" for v in VARIANTS),
        formatter_class=common.PlainFormatter)
    common.add_scenario(p)
    p.add_argument("--out", help="output folder (default results/<scenario>-comparison)")
    p.add_argument("--stop", type=common.SECONDS, help="stop time (s)")
    p.add_argument("--step", type=common.SECONDS, help="communication step (s)")
    p.add_argument("--engine", choices=ENGINES, default="fmpy")
    p.add_argument("--fmu-dir", default=str(FMU_DIR), help="where the FMUs are or are built")
    run_command.add_runtime_argument(p)
    p.add_argument("--override-constraints", action="store_true", help="run even if condition (25) is violated")
    p.set_defaults(func=_main)


def _main(args):
    summaries = compare(scenario=args.scenario, out=args.out, stop=args.stop, step=args.step, engine=args.engine,
                        fmu_dir=args.fmu_dir, override_constraints=args.override_constraints, runtime=args.runtime,
                        fmi=args.fmi, progress=True)
    print(table(summaries))
    return 0
