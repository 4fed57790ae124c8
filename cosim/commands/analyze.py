"""``wmr-cosim analyze``: linear analysis of the loop of each law each scenario asks for, into
results/analysis/<scenario>/."""

from pathlib import Path

from wmr_ismc.controller.parameters import KINEMATIC_LAWS

from ..config import scenario as scenarios
from . import common
from .run import add_runtime_argument


def register(subparsers):
    p = subparsers.add_parser("analyze", help="linear analysis of the loop: report.md with a verdict, linear.json, "
                                              "figures",
                              description="Linear analysis of the loop of a scenario with python-control, checked "
                                          "against the co-simulated FMUs: of the scenario's law and of every other "
                                          "kinematic law it sets gains for, side by side. Each scenario goes into "
                                          "its own folder, OUT/<scenario>/: report.md (for each law a verdict first: "
                                          "stable or not at the scenario's step, margins, the largest stable step, "
                                          "what to do), linear.json and each law's figures in OUT/<scenario>/<law>/.",
                              formatter_class=common.PlainFormatter)
    common.add_scenario(p, many=True)
    p.add_argument("--out", default="results/analysis",
                   help="parent folder: each scenario into OUT/<scenario>/ (default results/analysis)")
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
    from ..linear.laws import laws_of
    from ..linear.report import analyze
    from ..linear.summary import STAGES, resolve_backend  # matplotlib and python-control load only for this command

    backend = resolve_backend(args.backend, fmu_dir=args.fmu_dir, runtime=args.runtime)
    laws = [args.controller] if args.controller else None
    chosen = [(name, scenarios.load(name)) for name in args.scenario]  # a typo fails before any analysis
    chosen = [(name, sc, laws or laws_of(sc)) for name, sc in chosen]  # and so does a law it cannot analyse
    for name, sc, its_laws in chosen:
        out = Path(args.out) / sc.name
        bar = common.progress_bar((len(STAGES) + 1) * len(its_laws), sc.name, unit="stage")
        try:
            result = analyze(scenario=name, out=out, quick=args.quick, backend=backend, laws=its_laws,
                             progress=bar and (lambda stage, bar=bar: (bar.set_postfix_str(stage), bar.update(1))))
        finally:
            if bar is not None:
                bar.close()
        for law, d in result["laws"].items():
            v = d["verdict"]
            print(f"{sc.name}, {law} law: {'stable' if v['stable'] else 'UNSTABLE'} at h = {v['h']:.4g} s (largest "
                  f"stable step {v['h_stable']:.4g} s small signal, {d['step_size']['h_bound_torque_limit']:.4g} s "
                  f"under the torque limit); PM (discrete, as wired) v {v['margins']['v']['pm_deg']:.3g} deg, w "
                  f"{v['margins']['w']['pm_deg']:.3g} deg; {'meets' if v['meets_floors'] else 'below'} the floors; "
                  + _real_loop_line(v["real_loop"]))
        print(f"{sc.name}: report in {out / 'report.md'}")
    return 0


def _real_loop_line(r):
    """The printed line's part on the real loop (delay, lag, speed estimate, encoders)."""
    if not r["stable"]:
        return f"the real loop is UNSTABLE on channel {', '.join(r['unstable_channels'])}"
    return (f"the real loop: PM v {r['pm_deg']['v']:.3g} deg, w {r['pm_deg']['w']:.3g} deg, delay margin "
            f"{r['delay_margin_s']:.4g} s, {'meets' if r['meets_floors'] else 'below'} the floors")
