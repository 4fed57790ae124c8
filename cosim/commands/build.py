"""``wmr-cosim build``: write WMRController.fmu, WMRPlant.fmu and WMRSystem.ssp."""

from wmr_ismc.fmu_src import build


def register(subparsers):
    p = subparsers.add_parser("build", help="build the controller and plant FMUs and the SSP that wires them",
                              description=build.build.__doc__.split("\n")[0])
    p.add_argument("--out", default="build/fmus", help="output folder (default build/fmus)")
    p.set_defaults(func=_main)


def _main(args):
    for path in build.build(args.out).values():
        print(path)
    return 0
