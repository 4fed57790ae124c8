"""``wmr-cosim analyze``: linear analysis of the loop of each law a scenario asks for, report.md and linear.json."""

import logging

from wmr_ismc.controller.parameters import KINEMATIC_LAWS

from ..config import scenario as scenarios
from .run import add_runtime_argument

log = logging.getLogger(__name__)


def register(subparsers):
    p = subparsers.add_parser("analyze", help="linear analysis of the loop: report.md, linear.json, figures",
                              description="Linear analysis of the loop of a scenario (python-control), of its law "
                                          "and of every other kinematic law it sets gains for, side by side.")
    p.add_argument("--scenario", default="paper-circle",
                   help=f"built-in name ({', '.join(scenarios.builtin_names())}) or a TOML file")
    p.add_argument("--out", default="results/analysis", help="output folder (default results/analysis)")
    p.add_argument("--quick", action="store_true", help="fewer sweep points and shorter nonlinear checks")
    p.add_argument("--controller", choices=KINEMATIC_LAWS,
                   help="analyse this law only, with its gains in the scenario (default: the scenario's law and every "
                        "other law whose gains it sets)")
    p.add_argument("--backend", choices=("fmu", "inprocess"), default="fmu",
                   help="nonlinear checks: co-simulate the FMUs (default; built into --fmu-dir when missing or "
                        "stale) or run the library loop in process")
    p.add_argument("--fmu-dir", default="build/fmus", help="folder of the FMUs (default build/fmus)")
    add_runtime_argument(p, fmi=False)
    p.set_defaults(func=_main)


def _main(args):
    from ..linear.report import analyze
    from ..linear.summary import resolve_backend  # matplotlib and python-control load only for this command

    result = analyze(scenario=args.scenario, out=args.out, quick=args.quick,
                     backend=resolve_backend(args.backend, fmu_dir=args.fmu_dir, runtime=args.runtime),
                     laws=[args.controller] if args.controller else None)
    for law, d in result["laws"].items():
        st = d["step_size"]
        log.info("%s law: largest stable step %.4g s (small signal), %.4g s under the torque limit; PM (v, as wired) "
                 "%.3g deg", law, st["h_stable"], st["h_bound_torque_limit"], d["loops"]["as_wired"]["v"]["pm_deg"])
    log.info("wrote %s/report.md", args.out)
    return 0
