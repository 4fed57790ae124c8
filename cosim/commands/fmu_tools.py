"""``wmr-cosim info FMU`` and ``wmr-cosim validate FMU...``, after fmpy's own ``fmpy info``/``validate``."""

import logging
import os

log = logging.getLogger(__name__)


def info(fmu, causalities=("input", "output", "parameter")):
    """The model information and the variables of ``fmu`` as text, after fmpy's ``fmu_info``, with every
    column as wide as its longest cell (fmpy's cuts names longer than 18 characters).

    Raises
    ------
    ValueError
        If ``fmu`` is missing or not a zip archive (an FMU is one); ``validate`` says more about a file that is.
    """
    import zipfile

    from fmpy import supported_platforms
    from fmpy.model_description import read_model_description

    if not os.path.isfile(fmu):
        raise ValueError(f"{fmu}: no such file")
    if not zipfile.is_zipfile(fmu):
        raise ValueError(f"{fmu} is not an FMU: an FMU is a zip archive and this file is not one (truncated or "
                         "another kind of file?); rebuild it with `wmr-cosim build` or check the path")
    md = read_model_description(str(fmu), validate=False)
    kinds = [name for name, part in (("Model Exchange", md.modelExchange), ("Co-Simulation", md.coSimulation)) if part]
    fields = [("FMI Version", md.fmiVersion), ("FMI Type", ", ".join(kinds)), ("Model Name", md.modelName),
              ("Description", md.description), ("Platforms", ", ".join(supported_platforms(str(fmu)))),
              ("Continuous States", md.numberOfContinuousStates), ("Event Indicators", md.numberOfEventIndicators),
              ("Variables", len(md.modelVariables)), ("Generation Tool", md.generationTool)]
    experiment = md.defaultExperiment
    if experiment is not None:
        fields += [(f"Default {label}", value) for label, value in (
            ("Start Time", experiment.startTime), ("Stop Time", experiment.stopTime),
            ("Tolerance", experiment.tolerance), ("Step Size", experiment.stepSize)) if value is not None]
    lines = ["Model Info", ""] + [f"  {label:<22} {value}" for label, value in fields]
    rows = [("Name", "Causality", "Start Value", "Unit", "Description")] + [
        (v.name, v.causality, "" if v.start is None else str(v.start),
         (v.declaredType.unit if v.declaredType else v.unit) or "", v.description or "")
        for v in md.modelVariables if v.causality in causalities]
    widths = [max(len(row[i]) for row in rows) for i in range(4)]
    lines += ["", f"Variables ({', '.join(causalities)})", ""]
    lines += ["  " + "  ".join([row[0].ljust(widths[0]), row[1].ljust(widths[1]), row[2].rjust(widths[2]),
                                row[3].ljust(widths[3]), row[4]]).rstrip() for row in rows]
    return "\n".join(lines)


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
