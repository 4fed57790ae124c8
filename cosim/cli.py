"""``wmr-cosim``: one entry point, a subcommand per job.

Each subcommand lives in its own module with ``register(subparsers)``, which adds the
parser and sets ``func`` to a function of the parsed arguments returning an exit code.
Flags are kebab-case versions of the keyword arguments of the Python API.
"""

import logging
import sys

from .commands import analyze, build, common, compare, fmu_tools, run, sweep, tune

COMMANDS = (run, compare, analyze, sweep, tune, build, fmu_tools)


def main(argv=None):
    parser = common.OneLineParser(
        prog="wmr-cosim", formatter_class=common.PlainFormatter,
        description="Integral sliding mode control of a wheeled mobile robot as FMUs: run, compare, analyse, sweep, "
                    "tune, build. 'wmr-cosim COMMAND --help' tells more.",
        epilog=common.builtins_text())
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMANDS:
        module.register(subparsers)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return args.func(args)
    except (ValueError, RuntimeError, OSError) as error:
        logging.getLogger("wmr-cosim").error("%s", error)
        return 1


if __name__ == "__main__":
    sys.exit(main())
