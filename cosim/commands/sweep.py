"""``wmr-cosim sweep``: a parameter sweep or Monte Carlo run of a scenario on Dask (see :mod:`cosim.sweep`)."""

import logging
from pathlib import Path

from .. import sweep
from ..engine.runners import FMU_DIR
from . import common
from .run import add_runtime_argument

DRY_RUN_SHOWN = 10  # cases listed by --dry-run


def register(subparsers):
    p = subparsers.add_parser("sweep", help="run a parameter sweep or Monte Carlo study, write sweep.csv and sweep.md",
                              description="Run every case of a sweep file on a scenario, through the FMUs, on Dask "
                                          "(an embedded cluster or --scheduler); sweep.csv is written as the cases "
                                          "finish and a rerun skips the cases done. --dry-run shows the cases only. "
                                          "The file format: docs/sweeps.md.",
                              formatter_class=common.PlainFormatter)
    common.add_scenario(p)
    p.add_argument("--spec", required=True,
                   help=f"sweep file: built-in name ({', '.join(sweep.builtin_names())}) or a TOML file")
    p.add_argument("--dry-run", action="store_true",
                   help=f"print the number of cases and the first {DRY_RUN_SHOWN}, run nothing")
    p.add_argument("--workers", type=common.PROCESSES,
                   help="worker processes of the embedded cluster (default: CPU count)")
    p.add_argument("--scheduler", help="address of an existing Dask cluster, e.g. tcp://host:8786")
    p.add_argument("--out", help="output folder (default results/sweep-<spec>); a rerun skips the cases done")
    p.add_argument("--stop", type=common.SECONDS, help="override the scenario's stop time (s)")
    p.add_argument("--fmu-dir", default=str(FMU_DIR), help="where the FMUs are or are built (default build/fmus)")
    add_runtime_argument(p)
    p.add_argument("--retry-errors", action="store_true", help="rerun the cases recorded with status 'error'")
    p.add_argument("--case-timeout", type=common.SECONDS, default=sweep.CASE_TIMEOUT_S,
                   help="seconds a case may run; past it the case is an error and its worker is replaced "
                        f"(default {sweep.CASE_TIMEOUT_S:g})")
    p.add_argument("--no-report", dest="report", action="store_false", help="do not write sweep.md and figures")
    p.set_defaults(func=_main)


def dry_run(scenario, spec, stop=None, shown=DRY_RUN_SHOWN):
    """The text of ``--dry-run``: the number of cases of the sweep and a table of the first ``shown``."""
    sc, spec, cases = sweep.plan(scenario, spec, stop)
    varied = [p for p in spec.parameters if p.values is None or len(p.values) > 1]
    fixed = [p for p in spec.parameters if p not in varied]
    grid = [str(len(p.values)) for p in varied if p.values is not None]
    how = [f"grid {' x '.join(grid)}"] if len(grid) > 1 else []
    if spec.samples:
        how.append(f"{spec.samples} draws per grid point, seed {spec.seed}")
    lines = [f"sweep {spec.name} on {sc.name}: {len(cases)} cases" + (f" ({'; '.join(how)})" if how else "")]
    if fixed:
        lines.append("the same in every case: " + ", ".join(f"{p.label} = {_short(p.values[0])}" for p in fixed))
    lines.append(f"the first {shown}:" if len(cases) > shown else "the cases:")
    header = ["case"] + [p.label for p in varied]
    rows = [[str(c.index)] + [_short(c.values[p.label]) for p in varied] for c in cases[:shown]]
    widths = [max(len(r[k]) for r in [header] + rows) for k in range(len(header))]
    lines += ["  ".join(cell.rjust(w) for cell, w in zip(r, widths)) for r in [header] + rows]
    return "\n".join(lines)


def _short(value):
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _main(args):
    if args.dry_run:
        print(dry_run(args.scenario, args.spec, args.stop))
        return 0
    import distributed  # noqa: F401  (its import sets its loggers' levels; quieten them after it)

    if not args.verbose:
        # the scheduler of the embedded cluster lives in this process and logs every connection
        logging.getLogger("distributed").setLevel(logging.WARNING)
    summary = sweep.run(scenario=args.scenario, spec=args.spec, out=args.out, workers=args.workers,
                        scheduler=args.scheduler, stop=args.stop, fmu_dir=args.fmu_dir,
                        retry_errors=args.retry_errors, progress=True, report=args.report,
                        case_timeout=args.case_timeout, runtime=args.runtime, fmi=args.fmi)
    counts = ", ".join(f"{n} {status}" for status, n in summary["counts"].items() if n)
    print(f"sweep {summary['sweep']} on {summary['scenario']}: {summary['cases']} cases ({counts}; "
          f"{summary['skipped']} from an earlier run), success rate {100 * summary['success_rate']:.1f} %; "
          f"files in {Path(summary['csv']).parent}/")
    return 0
