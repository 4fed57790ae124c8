"""Scenarios: TOML files that set the run and override controller and plant parameters.

A scenario file has the keys ``description``, ``stop_time`` (s), ``step`` (s, the
communication step and controller sample time), ``record_interval`` (s), the table ``[robot]`` (the
robot, set in the plant and in the controller's model at once: :mod:`.robot`), and the tables
``[controller]`` and ``[plant]`` whose nested keys are parameter names
(``[controller.damped] k1 = 3.0`` sets ``damped.k1``), which override ``[robot]``. Unknown keys and
out-of-range values are errors naming the key. Built-in scenarios ship in ``cosim/scenarios/``.

A file's defaults fit its reference: each of ``[plant.initial] x, y, theta`` that it does not set is the
reference's pose at t = 0 (the robot starts on its path, at rest); without ``stop_time`` a sampled (CSV)
path runs to its last sample, the others 40 s. A relative trajectory file is read from the file's folder.

Gains belong to a law (``damped.*``, ``paper.*``, ``baseline.*``). A kinematic law none of whose
gains the scenario sets gets the closed-form choice for the scenario's reference and limits
(controller/gains.py, through :mod:`.reference`); ``given`` remembers which parameters the scenario
set, so that a changed reference or limit chooses them anew and a written file leaves them out.
"""

import dataclasses
import math
import os
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

import wmr_ismc.controller.parameters as controller_parameters
import wmr_ismc.plant.parameters as plant_parameters

from . import packaged, reference, robot

RUN_KEYS = {"description": str, "stop_time": float, "step": float, "record_interval": float}
TABLES = ("robot", "controller", "plant")
STOP_TIME = 40.0  # s, of a scenario file without stop_time whose reference is not sampled
START_POSE = ("initial.x", "initial.y", "initial.theta")
GAINS = {name for names in controller_parameters.LAW_GAINS.values() for name in names}


class ScenarioError(ValueError):
    """A scenario file that cannot be run as written."""


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A runnable scenario: run settings and fully resolved parameter sets."""

    name: str
    description: str
    stop_time: float
    step: float
    record_interval: float
    controller: dict
    plant: dict
    given: frozenset = frozenset()  # controller parameters the scenario sets (the rest: defaults, chosen gains)
    source: str = ""  # how the user named it: a built-in name or the file's path (for the remedies)
    robot: dict = dataclasses.field(default_factory=dict)  # its [robot] table, applied below controller and plant

    @property
    def steps(self):
        """Number of communication steps to stop_time."""
        return round(self.stop_time / self.step)

    @property
    def record_every(self):
        """Record every n-th communication point."""
        return max(1, round(self.record_interval / self.step))

    def replace(self, stop_time=None, step=None, record_interval=None, controller=None, plant=None):
        """A copy with run settings replaced and parameter overrides applied (checked)."""
        given = self.given | set(controller or ())
        return make(self.name, self.description,
                    self.stop_time if stop_time is None else stop_time,
                    self.step if step is None else step,
                    self.record_interval if record_interval is None else record_interval,
                    {**{k: v for k, v in self.controller.items() if k in given}, **(controller or {})},
                    {**self.plant, **(plant or {})}, source=self.source, robot_table=self.robot)

    @property
    def start(self):
        """{x, y, theta, v, w}: the robot's state at t = 0 (m, rad, m/s, rad/s)."""
        return {name.partition(".")[2]: self.plant[name] for name in START_POSE + ("initial.v", "initial.w")}

    @property
    def mismatches(self):
        """Where the controller's model differs from the robot simulated (:func:`.robot.mismatches`)."""
        return robot.mismatches(self.plant, self.controller)


def builtin_names():
    """Names of the scenarios shipped with the package."""
    return packaged.builtin_names("wmr_ismc.cosim.scenarios")


def _flatten(table, prefix=""):
    flat = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def make(name, description, stop_time, step, record_interval, controller=None, plant=None, source=None,
         robot_table=None):
    """Check the run settings and parameters and return a :class:`Scenario`.

    ``controller`` holds the parameters the scenario sets; a kinematic law whose gains are not among
    them gets the closed-form choice for the reference. ``source`` is how the user named the scenario
    (default ``name``). ``robot_table`` is a ``[robot]`` table: the plant and controller parameters it sets
    (:mod:`.robot`), which ``controller`` and ``plant`` override.
    """
    for key, value in (("stop_time", stop_time), ("step", step), ("record_interval", record_interval)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ScenarioError(f"{name}: {key} must be a positive number of seconds, got {value!r}")
    steps = stop_time / step
    if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
        raise ScenarioError(f"{name}: stop_time = {stop_time} s is not a whole number of steps of {step} s")
    if record_interval < step * (1 - 1e-9):
        raise ScenarioError(f"{name}: record_interval = {record_interval} s is shorter than step = {step} s")
    controller_values, plant_values = _resolve(name, robot_table, controller, plant)
    given = frozenset(controller or ())
    controller_values.update(reference.chosen_gains(controller_values, float(stop_time), given))
    return Scenario(name, description, float(stop_time), float(step), float(record_interval),
                    controller_values, plant_values, given, source or name, dict(robot_table or {}))


def _resolve(name, robot_table, controller, plant):
    """(controller values, plant values): the tables' defaults, then the [robot] table, then each side's own."""
    try:
        robot_plant, robot_controller = robot.split(robot_table or {})
        return (controller_parameters.resolve({**robot_controller, **(controller or {})}),
                plant_parameters.resolve({**robot_plant, **(plant or {})}))
    except (KeyError, ValueError) as error:
        message = error.args[0] if error.args else str(error)
        raise ScenarioError(f"{name}: {message}") from None


def _path_defaults(name, robot_table, controller, plant, step):
    """(stop time or None, {initial.*: value}) that a scenario file leaves to its reference: the pose of the
    reference at its start for each of x, y, theta not set, and a sampled path's end as the stop time.

    Nothing where the reference cannot be built (``make`` and the check of (25) then say why)."""
    values, _ = _resolve(name, robot_table, controller, plant)
    if values["trajectory.kind"] == "input":
        return None, {}
    try:
        path = reference.trajectory_of(values)
    except ValueError:
        return None, {}
    first = getattr(path, "t_start", 0.0)
    pose = dict(zip(START_POSE, path.sample(first)[:3]))
    end = getattr(path, "t_end", None)
    if isinstance(step, (int, float)) and math.isfinite(step) and step > 0 and end is not None:
        end = math.floor(end / step * (1 + 1e-12)) * step  # a whole number of steps, the last one on the last sample
    return end, {key: value for key, value in pose.items() if key not in plant}


def parse(text, name="<scenario>", base_dir=None, source=None):
    """A :class:`Scenario` from TOML text; ``base_dir`` resolves a relative trajectory file."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{name}: not valid TOML: {error}") from None
    unknown = set(data) - set(RUN_KEYS) - set(TABLES)
    if unknown:
        raise ScenarioError(f"{name}: unknown key(s) {', '.join(sorted(unknown))}; "
                            f"allowed: {', '.join(list(RUN_KEYS) + list(TABLES))}")
    for section in TABLES:
        if not isinstance(data.get(section, {}), dict):
            raise ScenarioError(f"{name}: '{section}' must be a table of parameters")
    if not isinstance(data.get("description", ""), str):
        raise ScenarioError(f"{name}: description must be text in quotes, got {data['description']!r}")
    robot_table, plant = data.get("robot", {}), _flatten(data.get("plant", {}))
    if any(isinstance(value, dict) for value in robot_table.values()):
        raise ScenarioError(f"{name}: [robot] holds values, not tables; known keys: {', '.join(robot.BY_KEY)}")
    controller = _flatten(data.get("controller", {}))
    trajectory_file = controller.get("trajectory.file")
    if isinstance(trajectory_file, str) and trajectory_file and base_dir is not None:
        # absolute, so that the scenario runs from any folder and a copy written elsewhere finds it
        controller["trajectory.file"] = os.path.abspath(Path(base_dir) / trajectory_file)
    step = data.get("step", 0.001)
    end, start = _path_defaults(name, robot_table, controller, plant, step)
    stop_time = data.get("stop_time", STOP_TIME if end is None else end)
    return make(name, data.get("description", ""), stop_time, step, data.get("record_interval", 0.01), controller,
                {**start, **plant}, source=source, robot_table=robot_table)


def _toml_value(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return str(value) if isinstance(value, int) else repr(float(value))  # int: a whole-number plant parameter


def dumps(sc, base_dir=None):
    """TOML text of a :class:`Scenario` that :func:`parse` reads back to an equal scenario.

    The ``[robot]`` table as the scenario gives it, then only the parameters that it sets and that differ
    from their defaults (the ``[robot]`` table's included), and the gains it sets (chosen gains are chosen
    again when it is read). A trajectory file is written relative to ``base_dir``, the folder the text is
    written into, so that the written file finds it from wherever it is run.
    """
    lines = [f"{key} = {_toml_value(getattr(sc, key))}" for key in RUN_KEYS]
    if sc.robot:
        lines += ["", "[robot]", *(f"{key} = {_toml_value(value)}" for key, value in sc.robot.items())]
    robot_plant, robot_controller = robot.split(sc.robot)  # a parameter [robot] sets is written if it differs
    for section, values, defaults in (("controller", sc.controller, {**controller_parameters.DEFAULTS,
                                                                     **robot_controller}),
                                      ("plant", sc.plant, {**plant_parameters.DEFAULTS, **robot_plant})):
        tables = {}
        for name, value in values.items():
            if section == "controller" and (name not in sc.given or (value == defaults[name] and name not in GAINS)):
                continue  # chosen gains are chosen again; a gain the scenario sets stays set, even to its default
            if section == "plant" and value == defaults[name] and name not in START_POSE:
                continue  # the start pose is written: a file that leaves it out starts on its reference
            if name == "trajectory.file" and value and base_dir is not None:
                value = _relative(value, base_dir)
            table, _, key = name.rpartition(".")
            tables.setdefault(table, []).append(f"{key} = {_toml_value(value)}")
        for table, entries in tables.items():
            lines += ["", f"[{section}{'.' + table if table else ''}]", *entries]
    return "\n".join(lines) + "\n"


def _relative(path, folder):
    """``path`` relative to ``folder`` where it can be (not across the drives of Windows), else absolute."""
    try:
        return Path(os.path.relpath(os.path.abspath(path), os.path.abspath(folder))).as_posix()
    except ValueError:
        return os.path.abspath(path)


def load(name_or_path):
    """Load a built-in scenario by name, or a scenario file by path."""
    text, name, folder = packaged.read_toml_text(name_or_path, "wmr_ismc.cosim.scenarios", "scenario", ScenarioError)
    return parse(text, name=name, base_dir=folder, source=str(name_or_path))
