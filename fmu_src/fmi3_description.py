"""modelDescription.xml of the FMI 3.0 native FMUs, from the tables of :mod:`fmu_src.description`.

The same variables as the FMI 2.0 description, with the same names, value references, units,
bounds and start values; what FMI 3.0 spells differently is spelled here: Float64 for Real,
start values as attributes (a String's as a Start element), dependencies by value reference,
the instantiationToken, ModelStructure elements per unknown, and the independent variable
``time`` that FMI 3.0 requires (its value reference follows the table's last). A model with
continuous states (the plant) is Model Exchange too, in the same description.
"""

import xml.etree.ElementTree as ET

from . import description

TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}

_COMMON = {
    "needsExecutionTool": "false",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canGetAndSetFMUState": "true",
    "canSerializeFMUState": "true",
    "providesDirectionalDerivatives": "false",
    "providesAdjointDerivatives": "false",
}
CO_SIMULATION = {
    **_COMMON,
    "canHandleVariableCommunicationStepSize": "true",
    "hasEventMode": "false",  # eventModeUsed is refused at instantiation
    "providesIntermediateUpdate": "false",
    "mightReturnEarlyFromDoStep": "false",
    "maxOutputDerivativeOrder": "0",
}
MODEL_EXCHANGE = {**_COMMON, "needsCompletedIntegratorStep": "false"}

TIME = description.Variable("time", "independent", "continuous", "Real", "s", "simulation time", None, None, None)


def time_reference(variables):
    """The value reference of ``time``: the one after the table's last."""
    return len(variables)


def _variable(parent, reference, var, references):
    attrib = {"name": var.name, "valueReference": str(reference), "causality": var.causality,
              "variability": var.variability, "description": var.description}
    element = ET.SubElement(parent, TYPES[var.type], attrib)
    if var.type == "Real" and var.unit:
        element.set("unit", var.unit)
    if var.start is not None and var.type != "String":
        element.set("start", description.format_start(var.type, var.start))
    if var.low is not None:
        element.set("min", description.format_start(var.type, var.low))
    if var.high is not None:
        element.set("max", description.format_start(var.type, var.high))
    if var.derivative is not None:
        element.set("derivative", references[var.derivative])
    if var.start is not None and var.type == "String":
        ET.SubElement(element, "Start", value=str(var.start))


def model_description(model_name, structure, guid, generation_tool, model_exchange=False):
    """The FMI 3.0 modelDescription.xml (bytes) of ``model_name`` from its
    :class:`fmu_src.description.Structure`."""
    variables = list(structure.variables)
    references = {v.name: str(i) for i, v in enumerate(variables)}
    references[TIME.name] = str(time_reference(variables))
    root = ET.Element("fmiModelDescription", fmiVersion="3.0", modelName=model_name,
                      description=description.MODEL_TEXT[model_name], generationTool=generation_tool,
                      instantiationToken=guid, variableNamingConvention="structured")
    if model_exchange:
        ET.SubElement(root, "ModelExchange", modelIdentifier=model_name, **MODEL_EXCHANGE)
    ET.SubElement(root, "CoSimulation", modelIdentifier=model_name, **CO_SIMULATION)
    units = ET.SubElement(root, "UnitDefinitions")
    for unit in sorted({v.unit for v in variables + [TIME] if v.type == "Real" and v.unit}):
        ET.SubElement(ET.SubElement(units, "Unit", name=unit), "BaseUnit", description.base_unit(unit))
    categories = ET.SubElement(root, "LogCategories")
    for name, text in description.LOG_CATEGORIES:
        ET.SubElement(categories, "Category", name=name, description=text.replace("fmi2", "fmi3"))
    ET.SubElement(root, "DefaultExperiment", description.DEFAULT_EXPERIMENT)
    model_variables = ET.SubElement(root, "ModelVariables")
    for reference, var in enumerate(variables + [TIME]):
        _variable(model_variables, reference, var, references)
    model_structure = ET.SubElement(root, "ModelStructure")
    outputs = structure.output_dependencies or {}
    for var in variables:
        if var.causality == "output":
            ET.SubElement(model_structure, "Output",
                          description.unknown_attributes("valueReference", references, var.name,
                                                         outputs.get(var.name, ())))
    for var in variables:
        if var.derivative is not None and model_exchange:
            ET.SubElement(model_structure, "ContinuousStateDerivative",
                          description.unknown_attributes("valueReference", references, var.name,
                                                         structure.derivative_dependencies[var.name]))
    for var in variables:
        if var.name in structure.initial:
            ET.SubElement(model_structure, "InitialUnknown",
                          description.unknown_attributes("valueReference", references, var.name,
                                                         structure.initial[var.name]))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def build_description(model_name, source_files):
    """sources/buildDescription.xml of an FMI 3.0 source FMU: the C files, compiled as C99 with libm."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model_name)
    files = ET.SubElement(configuration, "SourceFileSet", language="C99")
    for name in source_files:
        ET.SubElement(files, "SourceFile", name=name)
    ET.SubElement(configuration, "Library", name="m")
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"
