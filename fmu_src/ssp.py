"""SystemStructure.ssd of the SSPs: components wired by equal names, their parameters bound.

libcosim parses the SSD with a namespace-unaware parser, so the prefixes ssd:, ssc:, ssv: and
osp: are written literally. Without the OSP FixedStepAlgorithm annotation, libcosim's
``from_ssp_file`` without an explicit step crashes the process, so the annotation is always
written.
"""

import xml.etree.ElementTree as ET

from .description import DEFAULT_EXPERIMENT

NAMESPACES = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
_KIND = {"input": "input", "output": "output", "parameter": "parameter"}


def connections(components):
    """(start element, connector, end element, connector) for every input that an output of the same name in
    another component drives; an input no output names stays unconnected (the controller's desired.* without a
    reference component).

    ``components`` is a list of (name, source, variables).
    """
    producers = {}
    for name, _, variables in components:
        for v in variables:
            if v.causality == "output":
                producers.setdefault(v.name, []).append(name)
    result = []
    for name, _, variables in components:
        for v in variables:
            sources = [c for c in producers.get(v.name, ()) if c != name] if v.causality == "input" else []
            if len(sources) > 1:
                raise ValueError(f"{name} input {v.name} could be driven by {' and '.join(sources)}")
            if sources:
                result.append((sources[0], v.name, name, v.name))
    return result


def with_reference(controller_values):
    """(controller values, reference values) of the three-component system for the controller parameters
    ``controller_values`` of a two-component one: the reference generates the trajectory, the controller
    reads it from its desired.* inputs (trajectory.kind = 'input')."""
    reference = {k: v for k, v in controller_values.items() if k.startswith("trajectory.")}
    return {**controller_values, "trajectory.kind": "input"}, reference


def _value_text(var, value):
    if var.type == "Boolean":
        return "true" if value else "false"
    return repr(float(value)) if var.type == "Real" else str(value)


def system_structure(components, name="WMRSystem", values=None, parameter_set="default",
                     step_size=float(DEFAULT_EXPERIMENT["stepSize"]), stop_time=float(DEFAULT_EXPERIMENT["stopTime"])):
    """The SSD text for ``components``: a list of (name, source, variables).

    ``variables`` are :class:`fmu_src.description.Variable`; every parameter is bound in the component's
    parameter set ``parameter_set``, to its value in ``values[component]`` if given, else its default.
    """
    values = values or {}
    driven = {(end, connector) for _, _, end, connector in connections(components)}
    root = ET.Element("ssd:SystemStructureDescription", {f"xmlns:{k}": v for k, v in NAMESPACES.items()},
                      name=name, version="1.0")
    system = ET.SubElement(root, "ssd:System", name=name)
    elements = ET.SubElement(system, "ssd:Elements")
    for element, source, variables in components:
        component = ET.SubElement(elements, "ssd:Component", name=element, source=source,
                                  type="application/x-fmu-sharedlibrary")
        connectors = ET.SubElement(component, "ssd:Connectors")
        for v in variables:
            if v.causality not in _KIND:
                continue  # a local (the derivative of a state): not a connector
            connector = ET.SubElement(connectors, "ssd:Connector", name=v.name, kind=_KIND[v.causality])
            ET.SubElement(connector, f"ssc:{v.type}")
        bindings = ET.SubElement(ET.SubElement(component, "ssd:ParameterBindings"), "ssd:ParameterBinding")
        parameter_set_element = ET.SubElement(ET.SubElement(bindings, "ssd:ParameterValues"), "ssv:ParameterSet",
                                      version="1.0", name=parameter_set)
        parameters = ET.SubElement(parameter_set_element, "ssv:Parameters")
        for v in variables:
            if v.causality == "parameter" or (v.causality == "input" and (element, v.name) not in driven):
                # an input nothing drives is bound to its start value: a master that checks that every
                # input is connected or given a value (this project's) runs the system as it is
                value = values.get(element, {}).get(v.name, v.start)
                ET.SubElement(ET.SubElement(parameters, "ssv:Parameter", name=v.name), f"ssv:{v.type}",
                              value=_value_text(v, value))
    wires = ET.SubElement(system, "ssd:Connections")
    for start, start_connector, end, end_connector in connections(components):
        ET.SubElement(wires, "ssd:Connection", startElement=start, startConnector=start_connector,
                      endElement=end, endConnector=end_connector)
    experiment = ET.SubElement(root, "ssd:DefaultExperiment", startTime=DEFAULT_EXPERIMENT["startTime"],
                               stopTime=repr(float(stop_time)))
    annotation = ET.SubElement(ET.SubElement(experiment, "ssd:Annotations"), "ssc:Annotation",
                               type="com.opensimulationplatform")
    ET.SubElement(ET.SubElement(annotation, "osp:Algorithm"), "osp:FixedStepAlgorithm",
                  baseStepSize=repr(step_size))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"
