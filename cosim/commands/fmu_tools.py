"""``wmr-cosim info FMU`` and ``wmr-cosim validate FMU...``, after fmpy's own ``fmpy info``/``validate``."""

import logging
import os

log = logging.getLogger(__name__)


def info(fmu, causalities=("input", "output", "parameter")):
    """The model information and the variables of ``fmu`` as text (fmpy's ``fmu_info``).

    Raises
    ------
    ValueError
        If ``fmu`` is missing or not a zip archive (an FMU is one); ``validate`` says more about a file that is.
    """
    import zipfile

    from fmpy.util import fmu_info

    if not os.path.isfile(fmu):
        raise ValueError(f"{fmu}: no such file")
    if not zipfile.is_zipfile(fmu):
        raise ValueError(f"{fmu} is not an FMU: an FMU is a zip archive and this file is not one (truncated or "
                         "another kind of file?); rebuild it with `wmr-cosim build` or check the path")
    return fmu_info(str(fmu), causalities=list(causalities))


def validate(fmus):
    """Problems of each FMU found by ``fmpy.validation.validate_fmu``.

    Returns
    -------
    dict
        Path -> list of problem texts (empty when the FMU is valid).
    """
    from fmpy.validation import validate_fmu

    problems = {}
    for fmu in fmus:
        try:
            problems[fmu] = list(validate_fmu(str(fmu)))
        except Exception as error:  # fmpy raises anything from zip to XML errors; report, go on
            problems[fmu] = [f"cannot be read: {error}"]
    return problems


def register(subparsers):
    p = subparsers.add_parser("info", help="print the model information and variables of an FMU",
                              description="Print the model information and the inputs, outputs and parameters of "
                                          "an FMU (fmpy's fmu_info).")
    p.add_argument("fmu", help="FMU file")
    p.add_argument("--all", action="store_true", help="list every variable, not only inputs, outputs, parameters")
    p.set_defaults(func=_info)
    p = subparsers.add_parser("validate", help="validate FMUs (model description, structure); exit 1 on problems",
                              description="Check each FMU with fmpy.validation (model description, structure); "
                                          "prints the problems and exits with 1 if there are any.")
    p.add_argument("fmus", nargs="+", metavar="FMU", help="FMU files")
    p.set_defaults(func=_validate)


def _info(args):
    causalities = ("input", "output", "parameter", "calculatedParameter", "local", "independent") if args.all \
        else ("input", "output", "parameter")
    print(info(args.fmu, causalities))
    return 0


def _validate(args):
    problems = validate(args.fmus)
    for fmu, found in problems.items():
        if found:
            print(f"{fmu}: {len(found)} problem(s)")
            for problem in found:
                print(f"  - {problem}")
        else:
            print(f"{fmu}: valid")
    return 1 if any(problems.values()) else 0
