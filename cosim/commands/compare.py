"""``wmr-cosim compare``: the paper's comparisons in one go.

Six runs of one scenario through the same engine: the scenario's controller, the same without the
auxiliary anti-saturation system, without the disturbance observer, the Kanayama + computed-torque
baseline, and side by side the default law with its default gains (``damped``, issue 10) and the
printed law with the paper's gains (``printed``). Each run goes into its own subfolder (results.csv,
summary.json); the overlays and ``comparison.md`` go into the output folder.
"""

import logging
from pathlib import Path

from wmr_ismc.controller.parameters import DEFAULTS

from ..config import scenario as scenarios
from ..engine.runners import ENGINES, FMU_DIR
from ..records import csv_file as results
from ..records import metrics, plots
from . import run as run_command

log = logging.getLogger(__name__)

# label -> keyword arguments of run_command.run
VARIANTS = {
    "full": {},
    "no-aux": {"aux": False},
    "no-observer": {"observer": False},
    "baseline": {"controller": "baseline"},
    "damped": {"gains": {name: DEFAULTS[name] for name in ("law", "gain.k1", "gain.k2", "gain.k3")}},
    "printed": {"gains": {"law": "paper", "gain.k1": 0.9, "gain.k2": 5.0 / 3.0, "gain.k3": 1.4}},
}

# (summary key, column title) of the table
TABLE = (
    ("pos_err_late_max_m", "late max position error (m)"),
    ("heading_err_late_max_rad", "late max heading error (rad)"),
    ("pos_err_final_m", "final position error (m)"),
    ("settle_time_1cm_s", "settled within 1 cm (s)"),
    ("tau_commanded_abs_max_Nm", "max commanded torque (N.m)"),
    ("tau_excess_integral_Nms", "torque above the limit, integral (N.m.s)"),
    ("saturated_time_fraction", "saturated time fraction"),
    ("observer_err_late_max_Nm", "late max observer error (N.m)"),
)


def compare(scenario="paper-circle", out=None, stop=None, step=None, engine="fmpy", fmu_dir=FMU_DIR,
            override_constraints=False, runtime="native", fmi=2):
    """Run the six variants of ``scenario``; write overlays and ``comparison.md`` into ``out``.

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

    Returns
    -------
    dict
        Label -> summary.
    """
    out = Path(out) if out is not None else Path("results") / f"{Path(str(scenario)).stem}-comparison"
    out.mkdir(parents=True, exist_ok=True)
    summaries, runs = {}, {}
    for label, variant in VARIANTS.items():
        options = {key: value for key, value in variant.items() if key != "gains"}
        chosen = scenarios.load(scenario).replace(controller=variant["gains"]) if "gains" in variant else scenario
        summaries[label] = run_command.run(scenario=chosen, stop=stop, step=step, engine=engine, out=out / label,
                                           fmu_dir=fmu_dir, override_constraints=override_constraints, plot=False,
                                           runtime=runtime, fmi=fmi, **options)
        runs[label] = results.read(out / label / "results.csv")
    plots.plot_comparison(runs, out, tau_max=scenarios.load(scenario).plant["limit.tau_max"])
    (out / "comparison.md").write_text(table(summaries))
    log.info("wrote the comparison of %s into %s", ", ".join(VARIANTS), out)
    return summaries


def table(summaries):
    """A Markdown table of the metrics, one row per variant."""
    lines = ["| variant | " + " | ".join(title for _, title in TABLE) + " |",
             "|---" * (len(TABLE) + 1) + "|"]
    for label, summary in summaries.items():
        cells = [_cell(summary.get(key)) for key, _ in TABLE]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    first = next(iter(summaries.values()))
    lines += ["", f"Scenario `{first['scenario']}`, engine {first['engine']}, step {first['step_s']} s, "
                  f"stop {first['stop_time_s']} s. Metrics as defined in `cosim/records/metrics.py` "
                  f"(late = last quarter of the run; settling band {metrics.SETTLE_BAND} m)."]
    return "\n".join(lines) + "\n"


def _cell(value):
    if value is None:
        return "-"
    if isinstance(value, float) and value != value:
        return "never"  # a NaN settling time: the run never settled
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def register(subparsers):
    p = subparsers.add_parser("compare", help="full controller, no aux, no observer, baseline, damped and printed laws",
                              description=compare.__doc__.split("\n")[0])
    p.add_argument("--scenario", default="paper-circle", help="built-in name or a TOML file")
    p.add_argument("--out", help="output folder (default results/<scenario>-comparison)")
    p.add_argument("--stop", type=float, help="stop time (s)")
    p.add_argument("--step", type=float, help="communication step (s)")
    p.add_argument("--engine", choices=ENGINES, default="fmpy")
    p.add_argument("--fmu-dir", default=str(FMU_DIR), help="where the FMUs are or are built")
    run_command.add_runtime_argument(p)
    p.add_argument("--override-constraints", action="store_true", help="run even if condition (25) is violated")
    p.set_defaults(func=_main)


def _main(args):
    summaries = compare(scenario=args.scenario, out=args.out, stop=args.stop, step=args.step, engine=args.engine,
                        fmu_dir=args.fmu_dir, override_constraints=args.override_constraints, runtime=args.runtime,
                        fmi=args.fmi)
    print(table(summaries), end="")
    return 0
