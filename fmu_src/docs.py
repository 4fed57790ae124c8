"""The variables tables of docs/fmu.md, generated from the same tables as the FMUs.

``python -m wmr_ismc.fmu_src.docs`` prints them; tests/fmu/test_fmu.py checks that docs/fmu.md holds
exactly this text between the ``<!-- variables:NAME -->`` and ``<!-- end -->`` markers.
"""

from . import description


def _cell(value):
    return str(value).replace("|", "\\|")


def _start(var):
    if var.start is None:
        return ""
    if var.type == "Boolean":
        return "true" if var.start else "false"
    return repr(var.start) if var.type == "String" else description.format_start(var.type, var.start)


def _range(var):
    if var.low is None and var.high is None:
        return ""
    low, high = ("" if bound is None else description.format_start(var.type, bound) for bound in (var.low, var.high))
    return f"[{low}, {high}]"


def variables_table(variables):
    """A markdown table: name, causality, variability, type, unit, start, [min, max], description."""
    lines = ["| name | causality | variability | type | unit | start | [min, max] | description |",
             "|---|---|---|---|---|---|---|---|"]
    for v in variables:
        lines.append("| " + " | ".join(_cell(c) for c in (f"`{v.name}`", v.causality, v.variability, v.type,
                                                            v.unit, _start(v), _range(v), v.description)) + " |")
    return "\n".join(lines)


TABLES = {"controller": description.controller_variables, "plant": description.plant_variables,
          "reference": description.reference_variables}


def blocks():
    """{marker name: table text} for docs/fmu.md."""
    return {name: variables_table(make()) for name, make in TABLES.items()}


if __name__ == "__main__":
    for name, text in blocks().items():
        print(f"<!-- variables:{name} -->\n{text}\n<!-- end -->\n")
