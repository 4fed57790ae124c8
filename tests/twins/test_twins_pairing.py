"""The twins pair by construction: one C file per Python module of the same name, every C function declared in the
twins' headers compared with its Python twin by a test of tests/twins/, and every function of a paired Python module
either twinned in C or said to be Python's only, with the reason.

A law function added on one side only, or a C twin no test compares, fails here by name.
"""

import ast
import inspect
import re
from pathlib import Path

from wmr_ismc import controller
from wmr_ismc.controller import (baseline_law, bspline, check, damped_law, dynamic, heading, join, kinematic, lead,
                                 monitor, nominal_model, paper_law, parameters, sampled, speed_estimate, speed_limits,
                                 step_bound, trajectories)
from wmr_ismc.fmu_src import native_build

TWIN_TESTS = Path(__file__).resolve().parent
PYTHON = Path(controller.__file__).resolve().parent
C = native_build.CONTROLLER
MODEL_H = native_build.NATIVE / "src" / "model.h"
DECLARATION = re.compile(r"^(?!typedef|extern|#)[A-Za-z_][\w \*]*?\b(\w+)\(", re.M)

# controller/ modules without a C file of their own, and C files without a Python module
PYTHON_ONLY_MODULES = {"__init__": "make_controller's table: its C twin is WMRController/model.c's law_named",
                       "gains": "the closed-form gains, chosen before a run (cosim/config/reference.py)"}
C_ONLY_FILES = {"pyfloat": "Python's own float operations (min, max, %, math.hypot), compared with the builtins"}

# the Python twin of each C function (module.function, module.Class.method)
TWIN_OF = {
    "py_min": "builtins.min", "py_max": "builtins.max", "py_mod": "operator.mod", "py_hypot": "math.hypot",
    **{name: f"kinematic.{name}" for name in ("wrap_angle", "sigmas", "filter_sigmas", "tracking_error", "error_rates",
                                              "kinematic_law", "kinematic_law_rates", "lyapunov")},
    "nominal_model": "nominal_model.NominalModel.__init__", "nominal_torque": "nominal_model.NominalModel.torque",
    "nominal_acceleration": "nominal_model.NominalModel.acceleration",
    "nominal_friction": "nominal_model.NominalModel.friction",
    **{name: f"dynamic.{name}" for name in ("sliding_variable", "reaching_acceleration", "commanded_torque",
                                            "commanded_acceleration", "torque_for_acceleration", "observer_rate",
                                            "saturate", "filter_step", "auxiliary_step")},
    **{name: f"heading.{name}" for name in ("continued_heading", "hysteresis_jump", "offset_step")},
    **{name: f"speed_limits.{name}" for name in ("speed_limited", "linear_first", "linear_first_weight",
                                                 "linear_first_blend")},
    **{name: f"lead.{name}" for name in ("lead_merge_time", "faces_against", "passed", "start_lead", "read_ahead")},
    **{name: f"speed_estimate.{name}" for name in ("calibration_step", "calibration_factor", "pose_increments",
                                                   "tracker_gains", "tracker_step")},
    **{name: f"monitor.{name}" for name in ("window_average", "sign_changed", "likely_cause", "monitor_sample")},
    "velocity_gains": "parameters.velocity_gains",
    "condition_values": "check.condition_values", "sample_check": "check.SampleCheck.__init__",
    "check_sample": "check.SampleCheck.__call__",
    **{name: f"step_bound.{name}" for name in ("circle_criterion", "reaching_bound", "auxiliary_bound",
                                               "largest_sample_period", "divergence_scale", "divergence_limits",
                                               "rounded_down", "step_warning", "divergence_reason")},
    "largest_circle": "step_bound.largest_passing",
    "from_parameters": "trajectories.from_parameters", "sample_time": "trajectories.sample_time",
    "trajectory_sample": "trajectories.Circle.sample, trajectories.FigureEight.sample, trajectories.Line.sample, "
                         "trajectories.Sampled.sample",
    "free_trajectory": "(Python frees by reference counting)",
    "bspline_fit": "bspline.fit", "bspline_evaluate": "bspline.evaluate",
    "join_plan": "join.plan", "join_sample": "join.sample",
    "sampled_build": "sampled.SampledController.__init__", "sampled_sample": "sampled.SampledController.sample",
    "sampled_speeds": "sampled.SampledController._speeds", "sampled_start": "sampled.SampledController._start",
    "sampled_tracked": "sampled.SampledController._tracked", "sampled_due": "sampled.SampledController._due",
    "sampled_check_reference": "sampled.SampledController._check_reference",
    "paper_gains_build": "paper_law.PaperLaw.__init__", "paper_build": "paper_law.PaperLaw.__init__",
    **{f"paper_{name}": f"paper_law.PaperLaw._{name}" for name in (
        "check_reference", "advance", "kinematic", "law", "advance_parts", "limit_estimate", "heading",
        "angular_command", "limit_acceleration", "allocate")},
    "damped_build": "damped_law.DampedLaw.__init__",
    **{f"damped_{name}": f"damped_law.DampedLaw._{name}" for name in (
        "speeds", "start", "due", "tracked", "heading", "angular_command", "advance_parts", "limit_acceleration",
        "allocate", "limit_estimate")},
    "baseline_build": "baseline_law.BaselineLaw.__init__", "baseline_advance": "baseline_law.BaselineLaw._advance",
    "baseline_law": "baseline_law.BaselineLaw._law",
    "model_build": "make_controller", "model_free": "(Python frees by reference counting)",
    "model_reset": "sampled.SampledController.reset, paper_law.PaperLaw.reset, damped_law.DampedLaw.reset",
    "model_start": "fmu_src/python/controller_fmu.py WMRController._start",
    "model_step": "fmu_src/python/controller_fmu.py WMRController._step",
    "model_outputs": "the OUTPUTS attributes",
}

# what the paired Python modules hold without a C function of their own, and why
PYTHON_ONLY = {
    **{f"parameters.{name}": "the table's, before a build: config.h and variables.c are generated from it, and the "
       "glue checks each value against the bounds it carries" for name in ("check_value", "resolve")},
    "parameters.kinematic_gains": "the gains array of paper_build and damped_build, each law's own parameters",
    **{f"check.{name}": "offline, before a run (the check of (25) and its remedies)" for name in (
        "trajectory_bounds", "reference_span", "conditions", "physical_accelerations", "margin", "cause_of", "remedy",
        "enforce", "ConstraintError.__init__")},
    "step_bound.sample_period_terms": "the terms for reports; the C twin keeps their smallest (largest_sample_period)",
    "nominal_model.NominalModel.from_parameters": "the C twin reads Parameters in sampled_build",
    **{f"trajectories.{name}": "offline: the bounds of (25) before a run" for name in ("cruising", "sample_run")},
    **{f"trajectories.{name}": "static in trajectories.c: compared through from_parameters and trajectory_sample"
       for name in ("unicycle_reference", "mean", "rest_spans", "turn_at_rest", "read_csv", "shown", "csv_cells",
                    "csv_number", "column_name", "header_columns", "Circle.__init__", "Line.__init__",
                    "Sampled.__init__")},
    **{f"trajectories.Generator.{name}": "WMRReference.fmu's: its C twin is WMRReference/model.c (test_reference.py)"
       for name in ("__init__", "sample", "reset", "get_state", "set_state")},
    **{f"bspline.{name}": "static in bspline.c: compared through bspline_fit and bspline_evaluate" for name in (
        "clamped_knots", "basis_values", "basis_derivatives", "interval_of", "normal_equations", "banded_cholesky",
        "banded_solve", "taylor_pieces", "held_at_rest")},
    **{f"join.{name}": "static in join.c: compared through join_plan and join_sample" for name in (
        "hat_integrals", "motion", "velocity", "simpson_step", "knot_states", "residuals", "levenberg_marquardt",
        "guesses", "attempt", "within", "Problem.__init__")},
    "join.duration": "join[JOIN_DURATION] in C",
    **{f"sampled.SampledController.{name}": "the FMU state: the C glue copies ModelState as it is"
       for name in ("get_state", "set_state")},
    **{f"sampled.SampledController.{name}": "each law's own (abstract here)" for name in ("_advance", "_law")},
    **{f"trajectories.{name}": "static in trajectories.c: compared through trajectory_sample" for name in (
        "Sampled._hold_headings", "Sampled._moving_heading", "Sampled._speed", "Sampled._derivatives",
        "_Part.__init__", "_Part.held")},
    "sampled.SampledController._check_divergence": "static in sampled.c (check_divergence): compared through "
                                                   "sampled_sample",
    "sampled.SampledController._reference_input": "static in sampled.c (reference_input): compared through "
                                                  "sampled_sample",
}

PAIRED = (baseline_law, bspline, check, damped_law, dynamic, heading, join, kinematic, lead, monitor, nominal_model,
          paper_law, parameters, sampled, speed_estimate, speed_limits, step_bound, trajectories)


def compared():
    """{C function: [tests]}: the @compares marks of the tests of tests/twins/, read from their source (a name
    given as *NAME is a tuple of strings the module defines)."""
    marks = {}
    for path in sorted(TWIN_TESTS.glob("test_*.py")):
        tree = ast.parse(path.read_text())
        constants = {target.id: ast.literal_eval(node.value) for node in tree.body if isinstance(node, ast.Assign)
                     for target in node.targets if isinstance(target, ast.Name) and target.id.isupper()
                     and isinstance(node.value, ast.Tuple)
                     and all(isinstance(e, ast.Constant) for e in node.value.elts)}
        for test in (node for node in tree.body if isinstance(node, ast.FunctionDef)):
            for mark in test.decorator_list:
                if isinstance(mark, ast.Call) and getattr(mark.func, "id", None) == "compares":
                    for arg in mark.args:
                        names = constants[arg.value.id] if isinstance(arg, ast.Starred) else (arg.value,)
                        for name in names:
                            marks.setdefault(name, []).append(f"{path.name}::{test.name}")
    return marks


def declared(header):
    """The functions a C header declares."""
    text = header.read_text()
    text = text.split("#if N_STATES")[0]  # model.h: the Model Exchange functions a controller has none of
    return set(DECLARATION.findall(re.sub(r"/\*.*?\*/", "", text, flags=re.S)))


def python_functions(module):
    """'module.function' and 'module.Class.method' of every function a module defines (methods of its own classes,
    the private ones too: a law's hooks are methods with a leading underscore)."""
    name = module.__name__.rsplit(".", 1)[1]
    found = set()
    for attribute, value in vars(module).items():
        if getattr(value, "__module__", None) != module.__name__:
            continue
        if inspect.isfunction(value) and not attribute.startswith("_"):
            found.add(f"{name}.{attribute}")
        elif inspect.isclass(value) and not hasattr(value, "_fields"):  # a namedtuple's methods are its own
            found |= {f"{name}.{attribute}.{method}" for method, member in vars(value).items()
                      if inspect.isfunction(member) or isinstance(member, (classmethod, staticmethod))}
    return found


def test_each_c_file_pairs_with_a_python_module_of_its_name():
    modules = {path.stem for path in PYTHON.glob("*.py")} - set(PYTHON_ONLY_MODULES)
    c_files = {path.stem for path in C.glob("*.c")} - set(C_ONLY_FILES)
    assert modules == c_files, (f"without a C twin: {sorted(modules - c_files)}; without a Python module: "
                                f"{sorted(c_files - modules)} (fmu_src/native/controller/NAME.c pairs with "
                                "controller/NAME.py)")
    assert {path.stem for path in C.glob("*.h")} == {path.stem for path in C.glob("*.c")}, "one header per C file"
    assert set(native_build.CONTROLLER_FILES) == c_files | set(C_ONLY_FILES), "native_build compiles every twin"


def test_every_c_twin_has_a_differential_test():
    functions = set().union(*(declared(header) for header in C.glob("*.h"))) | declared(MODEL_H)
    marks = compared()
    untested = sorted(functions - set(marks))
    assert not untested, (f"C functions no test of tests/twins/ compares with their Python twin: {untested} (mark the "
                          "test that does with @compares(NAME), and name its twin in TWIN_OF)")
    unknown = sorted(set(marks) - functions)
    assert not unknown, f"tests mark C functions no header declares: {unknown}"
    assert sorted(functions - set(TWIN_OF)) == [], "every C function names its Python twin in TWIN_OF"


def test_every_python_function_of_a_paired_module_has_a_c_twin_or_a_reason():
    twinned = {name.strip() for twin in TWIN_OF.values() for name in twin.split(",")}
    functions = set().union(*(python_functions(module) for module in PAIRED))
    alone = sorted(functions - twinned - set(PYTHON_ONLY))
    assert not alone, (f"Python functions with no C twin and no reason: {alone} (write the twin in "
                       "fmu_src/native/controller/ and compare it in tests/twins/, or say in PYTHON_ONLY why not)")
    stale = sorted(set(PYTHON_ONLY) - functions)
    assert not stale, f"PYTHON_ONLY names functions that do not exist: {stale}"
