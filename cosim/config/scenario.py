"""Scenarios: TOML files that set the run and override controller and plant parameters.

A scenario file has the keys ``description``, ``stop_time`` (s), ``step`` (s, the
communication step and controller sample time), ``record_interval`` (s), and the tables
``[controller]`` and ``[plant]`` whose nested keys are parameter names
(``[controller.damped] k1 = 3.0`` sets ``damped.k1``). Unknown keys and out-of-range values are
errors naming the key. Built-in scenarios ship in ``cosim/scenarios/``.

Gains belong to a law (``damped.*``, ``paper.*``, ``baseline.*``). A kinematic law none of whose
gains the scenario sets gets the closed-form choice for the scenario's reference and limits
(controller/gains.py, through :mod:`.reference`); ``given`` remembers which parameters the scenario
set, so that a changed reference or limit chooses them anew and a written file leaves them out.
"""

import dataclasses
import math
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

import wmr_ismc.controller.parameters as controller_parameters
import wmr_ismc.plant.parameters as plant_parameters

from . import packaged, reference

RUN_KEYS = {"description": str, "stop_time": float, "step": float, "record_interval": float}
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
                    {**self.plant, **(plant or {})}, source=self.source)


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


def make(name, description, stop_time, step, record_interval, controller=None, plant=None, source=None):
    """Check the run settings and parameters and return a :class:`Scenario`.

    ``controller`` holds the parameters the scenario sets; a kinematic law whose gains are not among
    them gets the closed-form choice for the reference. ``source`` is how the user named the scenario
    (default ``name``).
    """
    for key, value in (("stop_time", stop_time), ("step", step), ("record_interval", record_interval)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ScenarioError(f"{name}: {key} must be a positive number of seconds, got {value!r}")
    steps = stop_time / step
    if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
        raise ScenarioError(f"{name}: stop_time = {stop_time} s is not a whole number of steps of {step} s")
    if record_interval < step * (1 - 1e-9):
        raise ScenarioError(f"{name}: record_interval = {record_interval} s is shorter than step = {step} s")
    try:
        controller_values = controller_parameters.resolve(controller)
        plant_values = plant_parameters.resolve(plant)
    except (KeyError, ValueError) as error:
        message = error.args[0] if error.args else str(error)
        raise ScenarioError(f"{name}: {message}") from None
    given = frozenset(controller or ())
    controller_values.update(reference.chosen_gains(controller_values, float(stop_time), given))
    return Scenario(name, description, float(stop_time), float(step), float(record_interval),
                    controller_values, plant_values, given, source or name)


def parse(text, name="<scenario>", base_dir=None, source=None):
    """A :class:`Scenario` from TOML text; ``base_dir`` resolves a relative trajectory file."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{name}: not valid TOML: {error}") from None
    unknown = set(data) - set(RUN_KEYS) - {"controller", "plant"}
    if unknown:
        raise ScenarioError(f"{name}: unknown key(s) {', '.join(sorted(unknown))}; "
                            f"allowed: {', '.join(list(RUN_KEYS) + ['controller', 'plant'])}")
    for section in ("controller", "plant"):
        if not isinstance(data.get(section, {}), dict):
            raise ScenarioError(f"{name}: '{section}' must be a table of parameters")
    controller = _flatten(data.get("controller", {}))
    trajectory_file = controller.get("trajectory.file")
    if trajectory_file and base_dir is not None and not Path(trajectory_file).is_absolute():
        controller["trajectory.file"] = str(Path(base_dir) / trajectory_file)
    return make(name, data.get("description", ""), data.get("stop_time", 40.0), data.get("step", 0.001),
                data.get("record_interval", 0.01), controller, _flatten(data.get("plant", {})), source=source)


def _toml_value(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return str(value) if isinstance(value, int) else repr(float(value))  # int: a whole-number plant parameter


def dumps(sc, base_dir=None):
    """TOML text of a :class:`Scenario` that :func:`parse` reads back to an equal scenario.

    Only parameters that the scenario sets and that differ from their defaults are written, and the
    gains it sets (chosen gains are chosen again when it is read); a trajectory file below ``base_dir``
    is written relative to it (``parse`` with the same ``base_dir`` resolves it).
    """
    lines = [f"{key} = {_toml_value(getattr(sc, key))}" for key in RUN_KEYS]
    for section, values, defaults in (("controller", sc.controller, controller_parameters.DEFAULTS),
                                      ("plant", sc.plant, plant_parameters.DEFAULTS)):
        tables = {}
        for name, value in values.items():
            if section == "controller" and (name not in sc.given or (value == defaults[name] and name not in GAINS)):
                continue  # chosen gains are chosen again; a gain the scenario sets stays set, even to its default
            if section == "plant" and value == defaults[name]:
                continue
            if name == "trajectory.file" and base_dir is not None and Path(value).is_relative_to(base_dir):
                value = Path(value).relative_to(base_dir).as_posix()
            table, _, key = name.rpartition(".")
            tables.setdefault(table, []).append(f"{key} = {_toml_value(value)}")
        for table, entries in tables.items():
            lines += ["", f"[{section}{'.' + table if table else ''}]", *entries]
    return "\n".join(lines) + "\n"


def load(name_or_path):
    """Load a built-in scenario by name, or a scenario file by path."""
    text, name, folder = packaged.read_toml_text(name_or_path, "wmr_ismc.cosim.scenarios", "scenario", ScenarioError)
    return parse(text, name=name, base_dir=folder, source=str(name_or_path))
