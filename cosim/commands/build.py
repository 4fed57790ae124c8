"""``wmr-cosim build``: write the FMUs and SSPs of each runtime and FMI version; with ``--scenario``, SSPs
that run that scenario.

``--scenario NAME|FILE`` writes, next to the FMUs of each runtime, ``<scenario>.ssp`` (controller and
plant) and ``<scenario>-reference.ssp`` (reference -> controller <- plant) whose parameter bindings,
step and stop time are the scenario's, in a parameter set named after the scenario: another SSP tool
runs what ``wmr-cosim run --scenario NAME`` runs.
"""

from wmr_ismc.fmu_src import build

from ..config import scenario as scenarios
from . import common


def register(subparsers):
    p = subparsers.add_parser("build", help="build the controller, plant and reference FMUs and the SSPs that wire them",
                              description="Build the controller, plant and reference FMUs and the SSPs that wire them, "
                                          "of each runtime, into OUT/native/ (C) and OUT/python/ (pythonfmu); the "
                                          "builds are reproducible, byte for byte. With --scenario, also SSPs that "
                                          "run that scenario. run, compare, analyze, sweep and tune build the FMUs "
                                          "into build/fmus/ of the current folder when they are missing or stale.",
                              formatter_class=common.PlainFormatter)
    p.add_argument("--runtime", choices=("all",) + build.RUNTIMES, default="all",
                   help="native (C), python (pythonfmu) or all (default); each into OUT/<runtime>/")
    p.add_argument("--fmi", choices=("all",) + tuple(map(str, build.FMI_VERSIONS)), default="all",
                   help="FMI version: 2, 3 (native only: WMRController-fmi3.fmu, ... beside the FMI 2.0 files) "
                        "or all (default)")
    p.add_argument("--out", default="build/fmus", help="output folder (default build/fmus)")
    p.add_argument("--scenario",
                   help=f"also write SSPs bound to this scenario: a built-in name ({', '.join(scenarios.builtin_names())}) "
                        "or a TOML file; OUT/<runtime>/<scenario>.ssp and <scenario>-reference.ssp")
    p.set_defaults(func=_main)


def _main(args):
    # the scenario first: a file that does not parse is refused before anything is built
    try:
        sc = scenarios.load(args.scenario) if args.scenario else None
    except scenarios.ScenarioError as error:
        raise scenarios.ScenarioError(f"--scenario {args.scenario}: {error}; nothing was built") from None
    for (_, fmi), paths in build.build_runtimes(args.out, args.runtime, args.fmi).items():
        for path in paths.values():
            print(path)
        if sc is not None:
            fmus = {model: paths[key] for key, model in build.MODEL_KEYS.items()}
            for path in build.build_scenario_ssps(paths["ssp"].parent, fmus, sc.name, sc.controller, sc.plant,
                                                  sc.step, sc.stop_time, fmi).values():
                print(path)
    return 0
