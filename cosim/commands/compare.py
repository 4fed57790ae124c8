"""``wmr-cosim compare``: the paper's comparisons in one go.

Seven runs of one scenario through the same engine, the variants of :data:`VARIANTS`: the scenario's
controller, the same without the auxiliary anti-saturation system, without the disturbance observer,
the Kanayama + computed-torque baseline, and side by side the default law with the gains a scenario
without gains gets (``damped``, the closed-form choice for its reference), the printed law with the
paper's gains (``printed``) and the default law with the gains the scenario sets for it (``tuned-damped``,
by ``wmr-cosim tune``). Each run goes into its own subfolder (results.csv, summary.json); the overlays
and ``comparison.md`` go into the output folder.
"""

import logging
from pathlib import Path

from wmr_ismc.controller.parameters import LAW_GAINS

from ..config import reference
from ..config import scenario as scenarios
from ..engine.runners import ENGINES, FMU_DIR
from ..records import csv_file as results
from ..records import metrics, plots
from . import run as run_command

log = logging.getLogger(__name__)

CHOSEN = "the closed-form choice"  # in a variant's controller overrides: the gains a scenario without gains gets
PRINTED = {"law": "paper", "paper.k1": 0.9, "paper.k2": 5.0 / 3.0, "paper.k3": 1.4}

# name, description, keyword arguments of run_command.run, controller overrides
VARIANTS = (
    ("full", "the scenario's own law and gains, observer and auxiliary system on", {}, {}),
    ("no-aux", "the same without the auxiliary anti-saturation system", {"aux": False}, {}),
    ("no-observer", "the same without the disturbance observer", {"observer": False}, {}),
    ("baseline", "Kanayama's kinematic law with a computed-torque velocity loop", {"controller": "baseline"}, {}),
    ("damped", "the default law with the gains a scenario without gains gets: the closed-form choice for this "
               "reference (controller/gains.py)", {}, {"law": "damped", "gains": CHOSEN}),
    ("printed", "the paper's law with the paper's gains k1 = 0.9, k2 = 5/3 (0.2 printed), k3 = 1.4", {}, PRINTED),
    ("tuned-damped", "the default law with the gains the scenario sets for it (chosen by wmr-cosim tune; the "
                     "closed-form choice where it sets none)", {}, {"law": "damped"}),
)


def variant_scenario(sc, overrides):
    """``sc`` with a variant's controller overrides (:data:`CHOSEN` gains: the closed-form choice)."""
    overrides = dict(overrides)
    if overrides.pop("gains", None) == CHOSEN:
        law = overrides["law"]
        chosen = reference.chosen_gains({**sc.controller, **overrides}, sc.stop_time, given=())
        overrides.update({name: chosen[name] for name in LAW_GAINS[law] if name in chosen})
    return sc.replace(controller=overrides) if overrides else sc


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
    """Run the variants of :data:`VARIANTS` on ``scenario``; write overlays and ``comparison.md`` into ``out``.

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
    sc = scenario if isinstance(scenario, scenarios.Scenario) else scenarios.load(scenario)
    summaries, runs = {}, {}
    for name, _, options, overrides in VARIANTS:
        summaries[name] = run_command.run(scenario=variant_scenario(sc, overrides), stop=stop, step=step,
                                          engine=engine, out=out / name, fmu_dir=fmu_dir,
                                          override_constraints=override_constraints, plot=False, runtime=runtime,
                                          fmi=fmi, **options)
        runs[name] = results.read(out / name / "results.csv")
    plots.plot_comparison(runs, out, tau_max=sc.plant["limit.tau_max"])
    (out / "comparison.md").write_text(table(summaries))
    log.info("wrote the comparison of %s into %s", ", ".join(summaries), out)
    return summaries


def table(summaries):
    """A Markdown table of the metrics, one row per variant."""
    lines = ["| variant | " + " | ".join(title for _, title in TABLE) + " |",
             "|---" * (len(TABLE) + 1) + "|"]
    for label, summary in summaries.items():
        cells = [_cell(summary.get(key)) for key, _ in TABLE]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    first = next(iter(summaries.values()))
    lines += [""] + [f"- `{name}`: {description}" for name, description, _, _ in VARIANTS if name in summaries]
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
    p = subparsers.add_parser("compare", help="full controller, no aux, no observer, baseline; the default law, the "
                                              "printed law and the tuned default law",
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
