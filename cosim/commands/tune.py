"""``wmr-cosim tune``: kinematic gains for a scenario, verified through the FMUs, written as a scenario TOML."""

import logging
import os

from wmr_ismc.controller.parameters import KINEMATIC_LAWS

from ..engine.runners import ENGINES, FMU_DIR
from ..tune import search
from ..tune.verify import REGIONS, tune_and_verify
from . import common

log = logging.getLogger(__name__)


def register(subparsers):
    p = subparsers.add_parser("tune", help="choose the gains of a law (damped: k1-k3, beta1, beta2; paper: k1-k3) "
                                           "for a scenario's trajectory and limits",
                              description="Choose the gains of a kinematic law (damped: k1, k2, k3, beta1, beta2; "
                                          "paper: k1, k2, k3) for a scenario's trajectory and limits: candidates "
                                          "that meet condition (25) with a margin and keep the start poses the "
                                          "scenario's own gains converge from, ranked by simulating the scenario; "
                                          "the scenario's own gains and the winner are then verified through the "
                                          "FMUs. Writes the tuned scenario TOML and prints a before/after table "
                                          "(Markdown).",
                              formatter_class=common.PlainFormatter)
    common.add_scenario(p)
    p.add_argument("--out", help="the tuned scenario TOML (default results/tune/<scenario>.toml)")
    p.add_argument("--margin", type=common.number("a fraction of each bound", low_included=True, high=0.5),
                   default=0.05,
                   help="every row of (25) must hold by this fraction of its bound (default 0.05)")
    p.add_argument("--late-error", type=common.number("a distance in metres"), default=0.005,
                   help="largest acceptable late position error in m (default 0.005)")
    p.add_argument("--engine", choices=ENGINES, default="fmpy",
                   help="engine that ranks the candidates and verifies before and after (default fmpy: through the "
                        "FMUs)")
    p.add_argument("--fmu-dir", default=str(FMU_DIR), help="where the FMUs are or are built (default build/fmus)")
    p.add_argument("--controller", choices=KINEMATIC_LAWS, help="the law to tune (default: the scenario's)")
    p.add_argument("--region", choices=REGIONS, default="lean",
                   help="start poses the choice must keep converging from (those the scenario's own gains converge "
                        "from): lean, 36 around the reference (default); grid, the 200 of the start-poses sweep; none")
    p.add_argument("--workers", type=common.PROCESSES, default=os.cpu_count() or 1,
                   help="processes that run the candidates (default: the CPU count)")
    p.add_argument("--step", type=common.SECONDS,
                   help="the host's communication step H (s), e.g. 0.05 for 20 Hz: the velocity loop is slowed until "
                        "H is within its sample-period bound, the gains are tuned and verified at H")
    p.set_defaults(func=_main)


def _main(args):
    bar = common.progress_bar(desc="tune", unit="run")

    def progress(done, total, stage):
        bar.total = total
        bar.set_postfix_str(stage, refresh=False)
        bar.update(done - bar.n)

    try:
        before, after, out = tune_and_verify(scenario=args.scenario, out=args.out, margin=args.margin,
                                             late_error=args.late_error, engine=args.engine, fmu_dir=args.fmu_dir,
                                             progress=progress if bar is not None else None,
                                             controller=args.controller, region=args.region, workers=args.workers,
                                             step=args.step)
    finally:
        if bar is not None:
            bar.close()
    print(search.table(before, after))
    print(f"\nwrote {out}")
    if not search.acceptable(after, args.late_error):
        log.warning("the tuned gains do not settle within 1 cm with a late error <= %g m", args.late_error)
        return 1
    return 0
