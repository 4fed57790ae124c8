"""``wmr-cosim sweep``: a parameter sweep or Monte Carlo run of a scenario on Dask (see :mod:`cosim.sweep`)."""

import json
import logging

from .. import sweep
from ..config import scenario as scenarios
from ..engine.runners import FMU_DIR
from .run import add_runtime_argument


def register(subparsers):
    p = subparsers.add_parser("sweep", help="run a parameter sweep or Monte Carlo study, write sweep.csv and sweep.md",
                              description=sweep.run.__doc__.split("\n")[0])
    p.add_argument("--scenario", default="paper-circle",
                   help=f"built-in name ({', '.join(scenarios.builtin_names())}) or a TOML file")
    p.add_argument("--spec", required=True,
                   help=f"sweep file: built-in name ({', '.join(sweep.builtin_names())}) or a TOML file")
    p.add_argument("--workers", type=int, help="worker processes of the embedded cluster (default: CPU count)")
    p.add_argument("--scheduler", help="address of an existing Dask cluster, e.g. tcp://host:8786")
    p.add_argument("--out", help="output folder (default results/sweep-<spec>); a rerun skips the cases done")
    p.add_argument("--stop", type=float, help="override the scenario's stop time (s)")
    p.add_argument("--fmu-dir", default=str(FMU_DIR), help="where the FMUs are or are built (default build/fmus)")
    add_runtime_argument(p)
    p.add_argument("--retry-errors", action="store_true", help="rerun the cases recorded with status 'error'")
    p.add_argument("--case-timeout", type=float, default=sweep.CASE_TIMEOUT_S,
                   help="seconds a case may run; past it the case is an error and its worker is replaced "
                        f"(default {sweep.CASE_TIMEOUT_S:g})")
    p.add_argument("--no-report", dest="report", action="store_false", help="do not write sweep.md and figures")
    p.set_defaults(func=_main)


def _main(args):
    import distributed  # noqa: F401  (its import sets its loggers' levels; quieten them after it)

    if not args.verbose:
        # the scheduler of the embedded cluster lives in this process and logs every connection
        logging.getLogger("distributed").setLevel(logging.WARNING)
    summary = sweep.run(scenario=args.scenario, spec=args.spec, out=args.out, workers=args.workers,
                        scheduler=args.scheduler, stop=args.stop, fmu_dir=args.fmu_dir,
                        retry_errors=args.retry_errors, progress=True, report=args.report,
                        case_timeout=args.case_timeout, runtime=args.runtime, fmi=args.fmi)
    print(json.dumps(summary, indent=2))
    return 0
