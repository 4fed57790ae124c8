"""The connections of a system and the checks made on them before t = 0.

Each problem is a :class:`~.errors.WiringError` naming the variable: an unknown component or
variable, a causality or type mismatch, an input driven twice or not at all, a parameter
that does not exist or has the wrong type, a recorded name that is ambiguous.
"""

import collections

from wmr_ismc.controller.trajectories import SIGNALS as DESIRED_SIGNALS

from .errors import WiringError
from .files import Connection
from .fmi_api import PYTHON_TYPES, api_of


def connect_by_name(descriptions):
    """Connections from every output to the inputs of the same name in the other components.

    Parameters
    ----------
    descriptions : dict of str to fmpy ModelDescription
    """
    outputs = collections.defaultdict(list)
    for component, md in descriptions.items():
        for v in md.modelVariables:
            if v.causality == "output":
                outputs[v.name].append(component)
    connections = []
    for component, md in descriptions.items():
        for v in md.modelVariables:
            sources = [s for s in outputs.get(v.name, ()) if s != component] if v.causality == "input" else []
            if len(sources) > 1:
                raise WiringError(f"input {component}.{v.name} could be driven by {', '.join(sources)}: "
                                  "connect it explicitly")
            if sources:
                connections.append(Connection(sources[0], v.name, component, v.name))
    return tuple(connections)


def check_wiring(descriptions, connections, parameters, record):
    """Raise :class:`WiringError` naming the first problem of the system; return the recorded variables.

    Parameters
    ----------
    descriptions : dict of str to fmpy ModelDescription
    connections : sequence of Connection
    parameters : dict of str to dict of str to value
    record : sequence of str
        Variable names; each must be the output of one component, or exist in only one.

    Returns
    -------
    list of (component, fmpy ModelVariable)
    """
    variables = {c: {v.name: v for v in md.modelVariables} for c, md in descriptions.items()}

    def lookup(component, name, role):
        if component not in variables:
            raise WiringError(f"{role} names unknown component {component!r}; components: {', '.join(variables)}")
        if name not in variables[component]:
            raise WiringError(f"{role}: unknown variable {component}.{name}")
        return variables[component][name]

    driven = {}
    for c in connections:
        role = f"connection {c.source}.{c.output} -> {c.target}.{c.input}"
        out, inp = lookup(c.source, c.output, role), lookup(c.target, c.input, role)
        if out.causality != "output":
            raise WiringError(f"{role}: {c.source}.{c.output} has causality {out.causality!r}, not 'output'")
        if inp.causality != "input":
            raise WiringError(f"{role}: {c.target}.{c.input} has causality {inp.causality!r}, not 'input'")
        versions = {component: descriptions[component].fmiVersion for component in (c.source, c.target)}
        if len(set(versions.values())) > 1:
            raise WiringError(f"{role}: {c.source} is an FMI {versions[c.source]} FMU, {c.target} an FMI "
                              f"{versions[c.target]} one: connect FMUs of one FMI version (wmr-cosim build --fmi)")
        if out.type != inp.type:
            raise WiringError(f"{role}: type mismatch, {c.source}.{c.output} is {out.type} "
                              f"but {c.target}.{c.input} is {inp.type}")
        if out.type not in api_of(descriptions[c.source]).types:
            raise WiringError(f"{role}: {out.type} connections are not supported")
        if (c.target, c.input) in driven:
            raise WiringError(f"input {c.target}.{c.input} is driven twice: by {driven[c.target, c.input]} "
                              f"and by {c.source}.{c.output}")
        driven[c.target, c.input] = f"{c.source}.{c.output}"
    for component, values in parameters.items():
        for name, value in values.items():
            v = lookup(component, name, "parameter")
            if v.causality not in ("parameter", "input"):
                raise WiringError(f"{component}.{name} has causality {v.causality!r}: only parameters and inputs "
                                  "can be given values")
            if (component, name) in driven:
                raise WiringError(f"{component}.{name} is both connected and given a value")
            if not isinstance(value, PYTHON_TYPES[v.type]) or (v.type != "Boolean" and isinstance(value, bool)):
                raise WiringError(f"{component}.{name} is {v.type}, cannot set it to {value!r}")
    for component, table in variables.items():
        for v in table.values():
            if v.causality == "input" and (component, v.name) not in driven \
                    and v.name not in parameters.get(component, {}):
                raise WiringError(f"input {component}.{v.name} is not connected: connect it or give it a value")
    recorded = []
    for name in record:
        owners = [c for c, table in variables.items() if name in table]
        # a connected signal has the same name at both ends: record it where it is produced
        producers = [c for c in owners if variables[c][name].causality == "output"]
        owners = producers if len(producers) == 1 else owners
        if len(owners) != 1:
            raise WiringError(f"recorded variable {name!r} is in {'no component' if not owners else ' and '.join(owners)}")
        v = variables[owners[0]][name]
        if v.type not in api_of(descriptions[owners[0]]).types:
            raise WiringError(f"recorded variable {owners[0]}.{name} is {v.type}; only numbers can be recorded")
        recorded.append((owners[0], v))
    return recorded


def controller_values(controller):
    """The controller's parameters and the start values of its inputs ``desired.*`` (read only with
    trajectory.kind = 'input'): its values in a system without a reference FMU, whose check above
    wants every input connected or given a value."""
    return {**controller, **{name: start for name, _, _, _, start in DESIRED_SIGNALS}}
