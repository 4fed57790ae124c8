"""``wmr-cosim build``: write WMRController.fmu, WMRPlant.fmu and WMRSystem.ssp of each runtime."""

from wmr_ismc.fmu_src import build

from . import common


def register(subparsers):
    p = subparsers.add_parser("build", help="build the controller and plant FMUs and the SSP that wires them",
                              description="Build WMRController.fmu, WMRPlant.fmu and WMRSystem.ssp of each runtime "
                                          "into OUT/native/ (C) and OUT/python/ (pythonfmu); the builds are "
                                          "reproducible, byte for byte. run, compare, analyze, sweep and tune build "
                                          "them into build/fmus/ of the current folder when missing or stale.",
                              formatter_class=common.PlainFormatter)
    p.add_argument("--runtime", choices=("all",) + build.RUNTIMES, default="all",
                   help="native (C), python (pythonfmu) or all (default); each into OUT/<runtime>/")
    p.add_argument("--out", default="build/fmus", help="output folder (default build/fmus)")
    p.set_defaults(func=_main)


def _main(args):
    for paths in build.build_runtimes(args.out, args.runtime).values():
        for path in paths.values():
            print(path)
    return 0
