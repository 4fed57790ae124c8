"""The model descriptions of both runtimes, from the parameter and signal tables.

pythonfmu 0.7.0 writes names, value references, causality, variability and descriptions (the
slaves pass them), but no units, no min/max, start values with only 16 digits, no
dependencies and no InitialUnknowns. :func:`rewrite` completes the XML from the same
parameter and signal tables that the slaves read, and checks that the two agree. The native
runtime (fmu_src/native_build.py) has no builder that writes XML: :func:`skeleton` writes what
pythonfmu would, and the same :func:`rewrite` completes it, so both runtimes' descriptions come
from one generator and differ only where the runtimes do (generationTool, SourceFiles, GUID).
"""

import re
import xml.etree.ElementTree as ET
from collections import namedtuple
from math import isfinite

from wmr_ismc import controller, plant
from wmr_ismc.controller.trajectories import SIGNALS as DESIRED_SIGNALS

# the order of the children of fmiModelDescription in the FMI 2.0 schema
_CHILD_ORDER = ("ModelExchange", "CoSimulation", "UnitDefinitions", "TypeDefinitions", "LogCategories",
                "DefaultExperiment", "VendorAnnotations", "ModelVariables", "ModelStructure")

DEFAULT_EXPERIMENT = {"startTime": "0.0", "stopTime": "40.0", "stepSize": "0.001"}

CAPABILITIES = {
    # the model and its code are all inside the FMU; it needs a Python runtime library, which is
    # a dependency like a C runtime, not a tool that the FMU couples to (docs/fmu.md)
    "needsExecutionTool": "false",
    "canHandleVariableCommunicationStepSize": "true",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
    "canInterpolateInputs": "false",
}

# derivative: for the time derivative of a continuous state (Model Exchange), the state's name
# Model Exchange (the native plant): the same promises, and no step event to report
ME_CAPABILITIES = {key: CAPABILITIES[key] for key in ("needsExecutionTool", "canBeInstantiatedOnlyOncePerProcess",
                                                      "canGetAndSetFMUstate", "canSerializeFMUstate")}
ME_CAPABILITIES["completedIntegratorStepNotNeeded"] = "true"

Variable = namedtuple("Variable", "name causality variability type unit description start low high strict derivative",
                      defaults=(False, None))

# the text of fmiModelDescription/@description, for both runtimes
MODEL_TEXT = {
    "WMRController": ("Integral sliding mode control of a wheeled mobile robot with disturbance observer "
                      "and auxiliary anti-saturation system, sampled once per communication point"),
    "WMRPlant": ("Differential-drive wheeled mobile robot with wheel-torque saturation and the paper's "
                 "disturbances, integrated with RK4"),
    "WMRReference": ("Reference trajectory for WMRController (circle, figure-eight, line or the fit of a CSV path) "
                     "as its desired.* inputs: the template for a planner"),
}

# the log categories pythonfmu 0.7.0 declares, in its order; the native glue uses the same
# (the generated config.h), so a host can select them by name with either runtime
LOG_CATEGORIES = (
    ("logStatusWarning", "Log messages with fmi2Warning status."),
    ("logStatusDiscard", "Log messages with fmi2Discard status."),
    ("logStatusError", "Log messages with fmi2Error status."),
    ("logStatusFatal", "Log messages with fmi2Fatal status."),
    ("logAll", "Log all messages."),
)

# SI base-unit exponents of the unit symbols used in the tables (FMI 2.0 BaseUnit attributes)
_SYMBOLS = {"m": {"m": 1}, "s": {"s": 1}, "kg": {"kg": 1}, "rad": {"rad": 1}, "N": {"kg": 1, "m": 1, "s": -2}}
_BASE_ORDER = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def base_unit(unit):
    """SI exponents of a unit written like ``N.m.s/rad`` or ``1/s2``, as BaseUnit attributes."""
    exponents = {}
    numerator, _, denominator = unit.partition("/")
    for part, sign in ((numerator, 1), (denominator, -1)):
        for token in filter(None, part.split(".")):
            match = re.fullmatch(r"([A-Za-z]+)(\d*)", token)
            if token == "1":
                continue
            if match is None or match.group(1) not in _SYMBOLS:
                raise ValueError(f"unit {unit!r}: cannot read {token!r}; known symbols: {', '.join(_SYMBOLS)}")
            power = sign * int(match.group(2) or 1)
            for base, exponent in _SYMBOLS[match.group(1)].items():
                exponents[base] = exponents.get(base, 0) + power * exponent
    return {base: str(exponents[base]) for base in _BASE_ORDER if exponents.get(base)}


def _type_of(default):
    if isinstance(default, bool):
        return "Boolean"
    return "String" if isinstance(default, str) else "Integer" if isinstance(default, int) else "Real"


def _parameters(table):
    return [Variable(p.name, "parameter", "fixed", _type_of(p.default), p.unit, p.description, p.default,
                     p.low if p.low is not None and isfinite(p.low) else None,
                     p.high if p.high is not None and isfinite(p.high) else None, p.strict) for p in table]


def controller_variables():
    """Variables of WMRController in value-reference order: inputs, outputs, parameters."""
    return ([Variable(s.name, "input", "continuous", "Real", s.unit, s.description, s.start, None, None)
             for s in controller.INPUTS]
            + [Variable(s.name, "output", "discrete", "Boolean" if s.name == "saturated" else "Real", s.unit,
                        s.description, None, None, None) for s in controller.OUTPUTS]
            + _parameters(controller.PARAMETERS))


# the parameters of WMRReference: the controller's trajectory.* rows
REFERENCE_PARAMETERS = tuple(p for p in controller.PARAMETERS if p.name.startswith("trajectory."))


def reference_variables():
    """Variables of WMRReference in value-reference order: outputs (the desired.* signals), parameters."""
    return ([Variable(name, "output", "discrete", "Real", unit, description, None, None, None)
             for name, _, unit, description, _ in DESIRED_SIGNALS]
            + _parameters(REFERENCE_PARAMETERS))


PLANT_DISCRETE_OUTPUTS = ("tau_applied.right", "tau_applied.left")
# the continuous states of the Model Exchange plant: the true state in the order of plant.STATE_NAMES, and the
# wheel angles, which the encoders report exactly there (Model Exchange refuses sensor.counts_per_rev > 0)
PLANT_STATES = ("true_pose.x", "true_pose.y", "true_pose.theta", "true_velocity.v", "true_velocity.w",
                "encoder.right", "encoder.left")
_DERIVATIVE_UNITS = {"m": "m/s", "rad": "rad/s", "m/s": "m/s2", "rad/s": "rad/s2"}


def plant_variables(model_exchange=False):
    """Variables of WMRPlant in value-reference order: inputs, outputs, parameters, and with
    ``model_exchange`` the time derivatives of the continuous states (local). In a plant that
    is also Model Exchange the applied torque is the saturated input at every instant, not only
    held over a step, so its variability is continuous there."""
    held = () if model_exchange else PLANT_DISCRETE_OUTPUTS
    variables = ([Variable(s.name, "input", "continuous", "Real", s.unit, s.description, 0.0, None, None)
                  for s in plant.INPUTS]
                 + [Variable(s.name, "output", "discrete" if s.name in held else "continuous",
                             "Real", s.unit, s.description, None, None, None) for s in plant.OUTPUTS]
                 + _parameters(plant.PARAMETERS))
    if model_exchange:
        units = {v.name: v.unit for v in variables}
        variables += [Variable(f"der({state})", "local", "continuous", "Real", _DERIVATIVE_UNITS[units[state]],
                               f"time derivative of {state} (model exchange)", None, None, None, False, state)
                      for state in PLANT_STATES]
    return variables


# -- dependencies -----------------------------------------------------------------------------
# Outputs: no output of either FMU depends directly on an input (a sample or an integration
# step happens only in doStep), so every Outputs entry has dependencies="".
# InitialUnknowns: what the value after exitInitializationMode depends on. The test
# test_fmu_dependencies checks each claimed independence by perturbation.

_POSE = ("pose.x", "pose.y", "pose.theta")
_VELOCITY = ("velocity.v", "velocity.w")
_DESIRED = tuple(signal[0] for signal in DESIRED_SIGNALS)  # read with trajectory.kind = 'input'


# The first controller sample reads the measured pose and velocity (the applied torque enters
# only the auxiliary system, from the second sample on); every output may depend on any
# parameter, which we list wholesale rather than tracking each gain.
CONTROLLER_INITIAL_INPUTS = {
    "tau.right": _POSE + _VELOCITY + _DESIRED, "tau.left": _POSE + _VELOCITY + _DESIRED,
    "saturated": _POSE + _VELOCITY + _DESIRED,
    # the planned join (from the first pose and speeds) and the start-up lead (from the first pose) are chosen
    # there: the reference starts at the robot, and so does everything measured against it
    "reference.x": _POSE + _VELOCITY + ("desired.x",), "reference.y": _POSE + _VELOCITY + ("desired.y",),
    "reference.theta": _POSE + _VELOCITY + ("desired.theta",), "reference.v": _POSE + _VELOCITY + ("desired.v",),
    "reference.w": _POSE + _VELOCITY + ("desired.w",),
    "path.x": ("desired.x",), "path.y": ("desired.y",), "path.error": _POSE + ("desired.x", "desired.y"),
    "virtual.v": _POSE + _VELOCITY + _DESIRED, "virtual.w": _POSE + _VELOCITY + _DESIRED,
    "error.x": _POSE + _VELOCITY + _DESIRED, "error.y": _POSE + _VELOCITY + _DESIRED,
    "error.theta": _POSE + _VELOCITY + _DESIRED,
    "error.v": _POSE + _VELOCITY + _DESIRED, "error.w": _POSE + _VELOCITY + _DESIRED,
    "sliding.v": _POSE + _VELOCITY + _DESIRED, "sliding.w": _POSE + _VELOCITY + _DESIRED,
    "estimate.right": (), "estimate.left": (), "auxiliary.v": (), "auxiliary.w": (),
    "heading.continued": _POSE + _VELOCITY + _DESIRED, "bumpless.w": (),
    "lyapunov": _POSE + _VELOCITY + _DESIRED,
    "step.max": (),
}

# The plant starts in its initial state; the applied torque starts at zero, the encoders at their start. The
# first measurement is the initial state with the first noise draw, the speeds read with the encoders' geometry
_DISTURBANCE = ("initial.theta", "robot.wheel_radius", "robot.half_track", "disturbance.torque_scale",
                "disturbance.force_scale")
_GEOMETRY = ("robot.wheel_radius", "robot.half_track", "sensor.wheel_radius", "sensor.half_track")
PLANT_INITIAL_PARAMETERS = {
    "pose.x": ("initial.x", "noise.x", "noise.seed"), "pose.y": ("initial.y", "noise.y", "noise.seed"),
    "pose.theta": ("initial.theta", "noise.theta", "noise.seed"),
    "velocity.v": ("initial.v", *_GEOMETRY, "noise.v", "noise.seed"),
    "velocity.w": ("initial.w", *_GEOMETRY, "noise.w", "noise.seed"),
    "tau_applied.right": (), "tau_applied.left": (),
    "disturbance.right": _DISTURBANCE, "disturbance.left": _DISTURBANCE,
    "true_pose.x": ("initial.x",), "true_pose.y": ("initial.y",), "true_pose.theta": ("initial.theta",),
    "true_velocity.v": ("initial.v",), "true_velocity.w": ("initial.w",),
    "encoder.right": (), "encoder.left": (),
}


def controller_initial_dependencies():
    params = tuple(p.name for p in controller.PARAMETERS)
    return {name: inputs + params for name, inputs in CONTROLLER_INITIAL_INPUTS.items()}


def plant_initial_dependencies(model_exchange=False):
    """With ``model_exchange`` the applied torque after initialisation is the saturated input."""
    dependencies = dict(PLANT_INITIAL_PARAMETERS)
    if model_exchange:
        for side in ("right", "left"):
            dependencies[f"tau_applied.{side}"] = (f"tau.{side}",)
        dependencies.update({f"der({state})": None for state in PLANT_STATES})  # None: on every known
    return dependencies


# Model Exchange: what an output or a derivative depends on within an instant (inputs and
# continuous states; time is not listed). In co-simulation no output depends on an input
# within a communication point; a plant that is both lists the Model Exchange dependencies,
# a superset for co-simulation.
_MOVING = ("true_pose.theta", "true_velocity.v", "true_velocity.w", "tau.right", "tau.left")
_SPEEDS = ("true_velocity.v", "true_velocity.w")
PLANT_OUTPUT_DEPENDENCIES = {"pose.x": ("true_pose.x",), "pose.y": ("true_pose.y",), "pose.theta": ("true_pose.theta",),
                             "velocity.v": ("true_velocity.v",), "velocity.w": ("true_velocity.w",),
                             "tau_applied.right": ("tau.right",), "tau_applied.left": ("tau.left",),
                             "disturbance.right": ("true_pose.theta",), "disturbance.left": ("true_pose.theta",)}
PLANT_DERIVATIVE_DEPENDENCIES = {"der(true_pose.x)": ("true_pose.theta", "true_velocity.v"),
                                 "der(true_pose.y)": ("true_pose.theta", "true_velocity.v"),
                                 "der(true_pose.theta)": ("true_velocity.w",), "der(true_velocity.v)": _MOVING,
                                 "der(true_velocity.w)": _MOVING, "der(encoder.right)": _SPEEDS,
                                 "der(encoder.left)": _SPEEDS}


Structure = namedtuple("Structure", "variables initial output_dependencies derivative_dependencies")
Structure.__doc__ = ("What a model description is written from: the variables, InitialUnknowns' dependencies, "
                     "and (Model Exchange only, else None) the outputs' and the derivatives' dependencies.")


def controller_structure(model_exchange=False):
    if model_exchange:
        raise ValueError("WMRController has no continuous states: it is co-simulation only")
    return Structure(controller_variables(), controller_initial_dependencies(), None, None)


def reference_structure(model_exchange=False):
    if model_exchange:
        raise ValueError("WMRReference has no continuous states: it is co-simulation only")
    return Structure(reference_variables(), reference_initial_dependencies(), None, None)


def plant_structure(model_exchange=False):
    if not model_exchange:
        return Structure(plant_variables(), plant_initial_dependencies(), None, None)
    return Structure(plant_variables(True), plant_initial_dependencies(True), PLANT_OUTPUT_DEPENDENCIES,
                     PLANT_DERIVATIVE_DEPENDENCIES)


def reference_initial_dependencies():
    """Every output of the first sample depends on the trajectory parameters only (the reference has no inputs)."""
    params = tuple(p.name for p in REFERENCE_PARAMETERS)
    return {name: params for name, _, _, _, _ in DESIRED_SIGNALS}


# -- XML ----------------------------------------------------------------------------------------

def format_start(kind, value):
    """The text of a start, min or max value of type ``kind`` (FMI 2.0's name: Real, Integer, Boolean, String)."""
    if kind == "Boolean":
        return "true" if value else "false"
    if kind == "Real":
        return repr(float(value))  # shortest text that reads back as the same double
    return str(int(value)) if kind == "Integer" else str(value)


def rewrite(xml_bytes, variables, initial_dependencies, guid, output_dependencies=None,
            derivative_dependencies=None):
    """The completed modelDescription.xml (bytes) for pythonfmu's ``xml_bytes``.

    ``output_dependencies`` and ``derivative_dependencies`` (name -> knowns) are given for a
    model that is also Model Exchange (:func:`skeleton` with ``model_exchange``).

    Raises
    ------
    ValueError
        If pythonfmu's variables differ from ``variables`` (names, order, causality, type).
    """
    root = ET.fromstring(xml_bytes)
    root.attrib.pop("generationDateAndTime", None)  # reproducible builds
    root.set("guid", guid)
    root.set("description", MODEL_TEXT[root.get("modelName")])
    root.set("generationTool", f"{root.get('generationTool')} + fmu_src/build.py")
    cosim = root.find("CoSimulation")
    for key, value in CAPABILITIES.items():
        cosim.set(key, value)
    if root.find("ModelExchange") is not None:
        root.set("numberOfEventIndicators", "0")
        for key, value in ME_CAPABILITIES.items():
            root.find("ModelExchange").set(key, value)

    model_variables = root.find("ModelVariables")
    elements = list(model_variables)
    found = [(e.get("name"), e.get("causality"), e[0].tag) for e in elements]
    expected = [(v.name, v.causality, v.type) for v in variables]
    if found != expected:
        raise ValueError(f"the slave's variables differ from the tables: {found} != {expected}")
    units = set()
    for element, var in zip(elements, variables):
        element.set("variability", var.variability)
        element.set("description", var.description)
        typed = element[0]
        typed.attrib.clear()
        if var.start is not None:
            typed.set("start", format_start(var.type, var.start))
        if var.type == "Real" and var.unit:
            typed.set("unit", var.unit)
            units.add(var.unit)
        if var.derivative is not None:
            typed.set("derivative", str(1 + [v.name for v in variables].index(var.derivative)))
        if var.low is not None:
            typed.set("min", format_start(var.type, var.low))
        if var.high is not None:
            typed.set("max", format_start(var.type, var.high))

    for tag in ("UnitDefinitions", "DefaultExperiment"):
        for old in root.findall(tag):
            root.remove(old)
    unit_definitions = ET.SubElement(root, "UnitDefinitions")
    for unit in sorted(units):
        ET.SubElement(ET.SubElement(unit_definitions, "Unit", name=unit), "BaseUnit", base_unit(unit))
    ET.SubElement(root, "DefaultExperiment", DEFAULT_EXPERIMENT)

    index = {v.name: str(i + 1) for i, v in enumerate(variables)}
    model_structure = root.find("ModelStructure")
    for child in list(model_structure):
        model_structure.remove(child)
    outputs = ET.SubElement(model_structure, "Outputs")
    derivatives = ET.SubElement(model_structure, "Derivatives") if derivative_dependencies else None
    initial = ET.SubElement(model_structure, "InitialUnknowns")
    for var in variables:
        if var.causality == "output":
            knowns = (output_dependencies or {}).get(var.name, ())
            ET.SubElement(outputs, "Unknown", unknown_attributes("index", index, var.name, knowns))
        if var.derivative is not None:
            knowns = derivative_dependencies[var.name]
            ET.SubElement(derivatives, "Unknown", unknown_attributes("index", index, var.name, knowns))
        if var.name in initial_dependencies:
            knowns = initial_dependencies[var.name]
            ET.SubElement(initial, "Unknown", unknown_attributes("index", index, var.name, knowns))

    children = sorted(root, key=lambda e: _CHILD_ORDER.index(e.tag))
    for child in list(root):
        root.remove(child)
    root.extend(children)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def unknown_attributes(key, reference, name, knowns):
    """The attributes of an Unknown (FMI 2.0, ``key`` index) or of a ModelStructure element (FMI 3.0,
    valueReference) that depends on ``knowns`` (names; None: on every known, no attribute)."""
    attrib = {key: reference[name]}
    if knowns is not None:
        deps = sorted(knowns, key=lambda known: int(reference[known]))
        attrib["dependencies"] = " ".join(reference[d] for d in deps)
        if deps:
            attrib["dependenciesKind"] = " ".join("dependent" for _ in deps)
    return attrib


def skeleton(model_name, variables, generation_tool, source_files=(), model_exchange=False):
    """The model description that pythonfmu would write for ``variables``, as bytes, for
    :func:`rewrite` to complete: the native runtime's description.

    ``source_files`` are listed in the SourceFiles of each interface (a source FMU); with
    ``model_exchange`` the FMU is Model Exchange as well as co-simulation.
    """
    root = ET.Element("fmiModelDescription", fmiVersion="2.0", modelName=model_name, guid="",
                      generationTool=generation_tool, variableNamingConvention="structured")
    interfaces = ("ModelExchange", "CoSimulation") if model_exchange else ("CoSimulation",)
    for interface in interfaces:
        element = ET.SubElement(root, interface, modelIdentifier=model_name, canNotUseMemoryManagementFunctions="true")
        if source_files:
            files = ET.SubElement(element, "SourceFiles")
            for name in source_files:
                ET.SubElement(files, "File", name=name)
    categories = ET.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        ET.SubElement(categories, "Category", name=name, description=text)
    model_variables = ET.SubElement(root, "ModelVariables")
    for reference, var in enumerate(variables):
        element = ET.SubElement(model_variables, "ScalarVariable", name=var.name, valueReference=str(reference),
                                causality=var.causality)
        ET.SubElement(element, var.type)
    ET.SubElement(root, "ModelStructure")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
