"""``wmr-cosim run``: simulate a scenario and write results.csv, summary.json and PNG plots.

Engines: ``fmpy`` (the default) co-simulates the controller and plant FMUs with
:mod:`cosim.engine.master`, Gauss-Seidel plant then controller; ``libcosim`` runs the same FMUs from
``WMRSystem.ssp`` with libcosim (Jacobi, so one step of delay); ``inprocess`` calls the
libraries directly, no FMU. The FMUs (``--runtime native``, the default, or ``python``) are
built into ``fmu_dir/<runtime>`` when missing or older than their sources.
"""

import json
import logging
import math
from pathlib import Path

from wmr_ismc.controller.parameters import LAWS
from wmr_ismc.controller.step_bound import largest_sample_period, step_warning

from ..config import reference as scenario_reference
from ..config import robot
from ..config import scenario as scenarios
from ..engine import inprocess, kernel
from ..engine.master import stepping_loop
from ..engine.runners import ENGINES, FMI_VERSIONS, FMU_DIR, REFERENCES, RUNTIMES, engine_runner, resolve_runtime
from ..records import csv_file as results
from ..records import metrics, painter, run_figures
from . import common

log = logging.getLogger(__name__)
CONTROLLERS = LAWS  # the parameter table's laws: damped (the default), paper, baseline
# engines whose controller's own warnings reach this log (the FMU's logger, the library's list): the controller
# itself warns of a step above its bound there
CONTROLLER_WARNINGS_FORWARDED = ("fmpy", "inprocess")


def run(scenario="paper-circle", step=None, stop=None, observer=True, aux=True, controller=None,
        engine="fmpy", out=None, record_interval=None, progress=False, override_constraints=False,
        fmu_dir=FMU_DIR, algorithm="gauss-seidel", plot=True, runtime="native", reference="internal", fmi=2,
        loop="auto"):
    """Run a scenario and write ``results.csv``, ``summary.json`` and PNG plots into ``out``.

    Parameters
    ----------
    scenario : str or cosim.config.scenario.Scenario
        Built-in name or path of a TOML file.
    step, stop, record_interval : float, optional
        Override the scenario's communication step, stop time and record interval (s).
    observer, aux : bool
        Switch the disturbance observer and the auxiliary anti-saturation system.
    controller : {'damped', 'paper', 'baseline'}, optional
        The law (``law`` of the parameter table); default the scenario's own.
    engine : {'fmpy', 'libcosim', 'inprocess'}
    out : path, optional
        Output folder, default ``results/<scenario>``.
    override_constraints : bool
        Run even if the gains violate condition (25) for the scenario's limits (logs a warning).
    fmu_dir : path
        Where the FMUs are, or are built (fmpy and libcosim engines), in ``<runtime>/``.
    algorithm : {'gauss-seidel', 'jacobi'}
        Ordering of the fmpy engine.
    plot : bool
        Write the PNG figures too.
    runtime : {'native', 'python'}
        The FMUs of the fmpy and libcosim engines: C, or pythonfmu; 'native' falls back to
        'python' with a warning where it cannot be built. summary.json records which ran.
    reference : {'internal', 'fmu'}
        The controller's own trajectory (two FMUs), or WMRReference.fmu generating it into the
        controller's desired.* inputs (three FMUs: reference -> controller <- plant).
    fmi : {2, 3}
        FMI version of the FMUs (3: native only, fmpy engine only); summary.json records it.
    loop : {'auto', 'kernel', 'python'}
        The stepping loop of the fmpy engine (:func:`cosim.engine.master.stepping_loop`): the
        compiled kernel where a C compiler is found (FMI 2.0); summary.json records which ran.

    Returns
    -------
    dict
        The summary that was written.
    """
    if controller is not None and controller not in CONTROLLERS:
        raise ValueError(f"unknown controller {controller!r}; choose one of {', '.join(CONTROLLERS)}")
    # started now, its first process imports matplotlib while the scenario is checked and run
    figures = painter.Painter() if plot else None
    sc = scenario if isinstance(scenario, scenarios.Scenario) else scenarios.load(scenario)
    law = {} if controller is None else {"law": controller}
    stop, record_interval = _fit_to_step(sc, step, stop, record_interval)
    sc = sc.replace(stop_time=stop, step=step, record_interval=record_interval,
                    controller={"switch.observer": observer, "switch.aux": aux, **law})
    controller = sc.controller["law"]
    scenario_reference.enforce(sc, override=override_constraints,
                               law_flag=f" --controller {controller}" if law else "")
    bound, label = largest_sample_period(sc.controller)
    if sc.step > bound and engine not in CONTROLLER_WARNINGS_FORWARDED:
        log.warning("%s: %s", sc.name, step_warning(sc.step, bound, label))
    runtime = resolve_runtime(runtime, fmi) if engine != "inprocess" else None
    runner = engine_runner(engine, fmu_dir, algorithm, runtime, reference, fmi, loop)
    out = Path(out) if out is not None else default_out(sc.name)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "results.csv"
    log.info("%s", run_line(sc, f"{engine} engine" + (f", {runtime} FMI {fmi}.0 FMUs" if runtime else "")))
    bar = common.progress_bar(sc.steps, out.name, unit="step", unit_scale=True) if progress else None
    try:
        with results.CsvWriter(csv_path, inprocess.RECORDED, fast_format=kernel.format_rows) as writer:
            # the fmpy master hands over blocks of rows, which the kernel formats
            rows = {"on_rows": writer.write_rows} if engine == "fmpy" else {"on_row": writer.write}
            wall = runner(sc, progress=bar and (lambda k: bar.update(k - bar.n)), **rows)
    finally:
        if bar is not None:
            bar.close()
    data = results.read(csv_path)
    summary = metrics.summarize(data, sc.plant["limit.tau_max"])
    summary.update(wall_time_s=wall, real_time_factor=sc.stop_time / wall, scenario=sc.name, engine=engine,
                   controller=controller, step_s=sc.step, stop_time_s=sc.stop_time, observer=observer, aux=aux,
                   record_interval_s=sc.record_interval, step_bound_s=bound,
                   start=sc.start, model_mismatch=sc.mismatches)
    if engine == "fmpy":
        summary["algorithm"] = algorithm
        summary["master_loop"] = stepping_loop(loop, f"{fmi}.0")
    if runtime is not None:
        summary["runtime"] = runtime
        summary["fmi"] = fmi
        summary["reference"] = reference
    (out / "summary.json").write_text(json.dumps(_json_safe(summary), indent=2) + "\n")
    if figures is not None:
        with figures:
            run_figures.plot_run(data, out, tau_max=sc.plant["limit.tau_max"], controller=sc.controller,
                                 painter=figures)
    return summary


def run_line(sc, how):
    """What a run of ``sc`` is about to do, in one line: the start pose, the law and its gains, where the
    controller's model differs from the robot simulated, ``how`` it runs, the step and the stop time."""
    at = {key: round(value, 4) + 0.0 for key, value in sc.start.items()}  # to 0.1 mm, + 0.0: no "-0"
    start = f"from ({at['x']:g} m, {at['y']:g} m, {at['theta']:g} rad)"
    start += f" at {at['v']:g} m/s, {at['w']:g} rad/s" if at["v"] or at["w"] else " at rest"
    differs = sc.mismatches
    model = f"; assumed other than the robot: {robot.mismatch_text(differs)}" if differs else ""
    return (f"running {sc.name} {start}: {scenario_reference.gains_note(sc)}{model}; {how}, step {sc.step:g} s to "
            f"{sc.stop_time:g} s")


def default_out(name):
    """The output folder of a run of scenario ``name`` without --out."""
    return Path("results") / name


def result_line(summary, out):
    """What a run found, in one line: settled, late errors, torques, where the files are."""
    settle, late = summary["settle_time_1cm_s"], summary["pos_err_late_max_m"]
    settled = f"within 1 cm from t = {settle:.4g} s" if math.isfinite(settle) else "not settled within 1 cm"
    late = f"{1e3 * late:.4g} mm" if late < 0.1 else f"{late:.4g} m"
    applied, commanded = summary["tau_applied_abs_max_Nm"], summary["tau_commanded_abs_max_Nm"]
    # the command only where the limit cut it: else it says nothing the applied torque does not (a row
    # records the torque applied over the step before it, so the two maxima differ a little)
    clipped = f" (commanded {commanded:.4g} N m)" if summary["saturated_time_fraction"] > 0 else ""
    return (f"{summary['scenario']}: {settled}; late position error {late}, "
            f"late heading error {summary['heading_err_late_max_rad']:.4g} rad; max |tau applied| "
            f"{applied:.4g} N m{clipped}{_monitored(summary)}; files in {Path(out)}/")


def _monitored(summary):
    """What the controller's monitor said, beside the figures: how often, and from when the first time."""
    said = ""
    for name, what in (("tracking_lost", "the controller found the robot lost"),
                       ("command_chatter", "its command chattering in saturation")):
        count = summary.get(f"{name}_episodes", 0)
        if count:
            said += f"; {what} from t = {summary[f'{name}_first_s']:.4g} s" + (f" ({count} times)" if count > 1 else "")
    return said


def _fit_to_step(sc, step, stop, record_interval):
    """(stop time, record interval) that a step given alone can run: recording follows the step when the
    scenario records more often, and the stop time is cut to a whole number of steps; each change is logged."""
    if not (isinstance(step, (int, float)) and math.isfinite(step) and step > 0):
        return stop, record_interval  # no step given, or one the scenario's check refuses naming it
    if record_interval is None and sc.record_interval < step * (1 - 1e-9):
        log.info("%s records every %g s, more often than the step: recording every step (%g s)",
                 sc.name, sc.record_interval, step)
        record_interval = step
    stop_time = sc.stop_time if stop is None else stop
    steps = stop_time / step
    if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
        whole = math.floor(steps) * step
        log.info("%g s is not a whole number of steps of %g s: stopping at %g s", stop_time, step, whole)
        stop = whole
    return stop, record_interval


def _json_safe(summary):
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in summary.items()}


def add_runtime_argument(parser, fmi=True):
    """The ``--runtime`` (and ``--fmi``) options of the commands that run the FMUs."""
    parser.add_argument("--runtime", choices=RUNTIMES, default="native",
                        help="FMUs to run: native (C, default; python where no C compiler is found) or python "
                             "(pythonfmu)")
    if fmi:
        parser.add_argument("--fmi", type=int, choices=FMI_VERSIONS, default=2,
                            help="FMI version of the FMUs: 2 (default) or 3 (native runtime and fmpy engine only)")


def register(subparsers):
    p = subparsers.add_parser("run", help="simulate a scenario, write results.csv, summary.json and figures",
                              description="Simulate a scenario and write results.csv, summary.json and the figures "
                                          "(paper Figs. 5-13) into results/<scenario>/ or --out.",
                              formatter_class=common.PlainFormatter)
    common.add_scenario(p)
    p.add_argument("--step", type=common.SECONDS, help="communication step and controller sample time (s)")
    p.add_argument("--stop", type=common.SECONDS, help="stop time (s)")
    p.add_argument("--record-interval", type=common.SECONDS, help="time between recorded rows (s)")
    p.add_argument("--no-observer", dest="observer", action="store_false", help="switch the disturbance observer off")
    p.add_argument("--no-aux", dest="aux", action="store_false", help="switch the auxiliary anti-saturation system off")
    p.add_argument("--controller", choices=CONTROLLERS, help="the law (default: the scenario's)")
    p.add_argument("--engine", choices=ENGINES, default="fmpy",
                   help="fmpy: the FMUs by this master (default); libcosim: the SSP by libcosim; "
                        "inprocess: the libraries without FMUs")
    add_runtime_argument(p)
    p.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default="gauss-seidel",
                   help="ordering of the fmpy engine (default gauss-seidel: plant, then controller)")
    p.add_argument("--reference", choices=REFERENCES, default="internal",
                   help="internal: the controller's own trajectory (WMRSystem.ssp, default); fmu: WMRReference.fmu "
                        "generates it into the controller's inputs (WMRReferenceSystem.ssp: three FMUs). A reference "
                        "from inputs has no future, so the controller plans no join or lead from its start: where "
                        "internal plans one, the runs differ (line 0.23 m, own-path 0.38 m, figure-eight 0.67 m; "
                        "equal where the start is on the path: paper-circle, unit-circle)")
    p.add_argument("--fmu-dir", default=str(FMU_DIR), help="where the FMUs are or are built (default build/fmus)")
    p.add_argument("--no-plot", dest="plot", action="store_false", help="do not write the PNG figures")
    p.add_argument("--out", help="output folder (default results/<scenario>)")
    p.add_argument("--override-constraints", action="store_true",
                   help="run even if the gains violate condition (25) (logs a warning)")
    p.set_defaults(func=_main)


def _main(args):
    summary = run(scenario=args.scenario, step=args.step, stop=args.stop, observer=args.observer, aux=args.aux,
                  controller=args.controller, engine=args.engine, out=args.out,
                  record_interval=args.record_interval, progress=True,
                  override_constraints=args.override_constraints, fmu_dir=args.fmu_dir,
                  algorithm=args.algorithm, plot=args.plot, runtime=args.runtime, reference=args.reference,
                  fmi=args.fmi)
    print(result_line(summary, args.out or default_out(summary["scenario"])))
    return 0
