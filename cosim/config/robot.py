"""A scenario's ``[robot]`` table: your robot, set in the plant and in the controller's model at once.

The plant is the robot a run simulates; the controller keeps its own model of it (``model.*``,
``limit.tau_max``), from which the law, its planned join and the checks of (25) work. A robot of your own
changes both, so ``[robot] mass = 20.0`` sets the plant's ``robot.mass`` and the controller's ``model.mass``.
``[plant.*]`` and ``[controller.*]`` set one side only and override ``[robot]``: that is how a scenario
models a controller that does not know the robot (model-mismatch), and :func:`mismatches` says where the
two differ, or where the encoders convert with another geometry than the robot's. Each row of :data:`ROWS`
maps a key to the parameters it sets, the robot's true one first; their units, bounds and descriptions are
those of the parameter tables, so a new key is one row here.
"""

from collections import namedtuple

import wmr_ismc.controller.parameters as controller_parameters
import wmr_ismc.plant.parameters as plant_parameters

Row = namedtuple("Row", "key plant controller")  # plant, controller: the parameter names the key sets

ROWS = (
    Row("mass", ("robot.mass",), ("model.mass",)),
    Row("inertia", ("robot.inertia",), ("model.inertia",)),
    # your robot's encoders assume its own geometry: [plant.sensor] sets a conversion that does not
    Row("wheel_radius", ("robot.wheel_radius", "sensor.wheel_radius"), ("model.wheel_radius",)),
    Row("half_track", ("robot.half_track", "sensor.half_track"), ("model.half_track",)),
    Row("wheel_friction", ("robot.wheel_friction",), ("model.wheel_friction",)),
    Row("coulomb_friction", ("robot.coulomb_friction",), ()),
    Row("tau_max", ("limit.tau_max",), ("limit.tau_max",)),
    Row("actuator_time_constant", ("actuator.time_constant",), ()),
    Row("counts_per_rev", ("sensor.counts_per_rev",), ()),
    Row("v_max", (), ("limit.v_max",)),
    Row("w_max", (), ("limit.w_max",)),
)
BY_KEY = {row.key: row for row in ROWS}
SIDES = (("plant", plant_parameters), ("controller", controller_parameters))


def split(table):
    """({plant parameter: value}, {controller parameter: value}) that a ``[robot]`` table sets, each checked.

    Raises KeyError for an unknown key and ValueError for a value out of its parameters' bounds, naming the key.
    """
    plant, controller = {}, {}
    for key, value in table.items():
        row = BY_KEY.get(key)
        if row is None:
            raise KeyError(f"unknown [robot] key {key!r}; known: {', '.join(BY_KEY)}")
        for (side, parameters), names, values in zip(SIDES, (row.plant, row.controller), (plant, controller)):
            for name in names:
                try:
                    values[name] = parameters.check_value(name, value)
                except ValueError as error:
                    raise ValueError(f"[robot] {key}: {error}") from None
    return plant, controller


def mismatches(plant, controller):
    """Each parameter of a row that assumes another robot than the one simulated, in the resolved ``plant`` and
    ``controller`` values: a list of {"key", "parameter" ("controller.model.mass", as a scenario file names it),
    "value", "robot" (the row's first plant parameter: the true value), "relative" (robot / value - 1)}."""
    found = []
    for row in ROWS:
        if not row.plant:
            continue  # nothing simulated to differ from
        true = plant[row.plant[0]]
        others = [("plant", name, plant[name]) for name in row.plant[1:]]
        others += [("controller", name, controller[name]) for name in row.controller]
        found += [{"key": row.key, "parameter": f"{side}.{name}", "value": value, "robot": true,
                   "relative": true / value - 1.0 if value else None} for side, name, value in others if value != true]
    return found


def mismatch_text(found):
    """What :func:`mismatches` found, for a person: "controller.model.mass = 10 kg (the robot: 13, +30 %), ..."."""
    return ", ".join(f"{d['parameter']} = {d['value']:.4g} {parameter(d['key']).unit} (the robot: {d['robot']:.4g}"
                     + (f", {100 * d['relative']:+.3g} %)" if d["relative"] is not None else ")") for d in found)


def parameter(key):
    """The parameter row (unit, bounds, description) of a key: that of its first plant parameter, or controller
    parameter where it sets none in the plant."""
    row = BY_KEY[key]
    name, table = (row.plant[0], plant_parameters) if row.plant else (row.controller[0], controller_parameters)
    return next(p for p in table.PARAMETERS if p.name == name)


def markdown_table():
    """The keys of ``[robot]`` as a Markdown table, for docs/scenarios.md (a test checks that it holds this)."""
    lines = ["| `[robot]` key | unit | sets in the plant | sets in the controller's model | what |",
             "|---|---|---|---|---|"]
    for row in ROWS:
        names = [", ".join(f"`{n}`" for n in names) or "-" for names in (row.plant, row.controller)]
        spec = parameter(row.key)
        lines.append(f"| `{row.key}` | {spec.unit} | {names[0]} | {names[1]} | {spec.description} |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(markdown_table())
