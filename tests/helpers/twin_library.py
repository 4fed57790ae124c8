"""The controller's C twins in one shared library, loaded with ctypes, for the differential tests of tests/twins/.

The library is native_build.build_twin_library's: the C files of fmu_src/native/controller/ and the model entry
WMRController/model.c, compiled with the FMUs' flags, with twin_support.c (the sizes of the structs the tests hold).
The structs of the generated config.h (Parameters, Inputs, Outputs) are read from its text, so that a parameter set
or a sample's inputs pass to C field for field by their FMU variable names.

:func:`compares` marks a test with the C functions it compares with their Python twins; tests/twins/
test_twins_pairing.py reads the marks from the tests' source and checks that every function the C headers declare
is marked somewhere. The edge values below are where the arithmetic turns.
"""

import ctypes
import math
import re
import struct
from pathlib import Path

from wmr_ismc.controller.parameters import resolve
from wmr_ismc.fmu_src import native_build
from wmr_ismc.plant.parameters import resolve as resolve_plant

HERE = Path(__file__).resolve().parent
PI = math.pi
ANGLE_EDGES = (PI, -PI, math.nextafter(PI, math.inf), math.nextafter(PI, 0.0), math.nextafter(-PI, -math.inf),
               math.nextafter(-PI, 0.0), 2 * PI, -2 * PI, 3 * PI, -3 * PI, 0.5 * PI, -0.5 * PI, 0.0, -0.0,
               PI + 0.5, -PI - 0.5, math.nextafter(PI + 0.5, math.inf), 5e-324)
NUMBER_EDGES = (0.0, -0.0, 1.0, -1.0, 5e-324, -5e-324, 1e-300, -1e-300, 2.2250738585072014e-308)
SPEED_EDGES = (0.0, -0.0, 1.0, -1.0, 0.01, -0.01, math.nextafter(1.0, 2.0), 0.75, -0.75)
TAU_MAX = 0.7
TORQUE_EDGES = (TAU_MAX, -TAU_MAX, math.nextafter(TAU_MAX, 1.0), math.nextafter(TAU_MAX, 0.0),
                math.nextafter(-TAU_MAX, -1.0), 0.0, -0.0, 0.35, -0.35)
C_TYPES = {"double": ctypes.c_double, "ModelInteger": ctypes.c_int, "ModelBoolean": ctypes.c_int,
           "const char *": ctypes.c_char_p}
FIELD = re.compile(r"^\s+(double|ModelInteger|ModelBoolean|const char \*) (\w+); /\* (\S+) \[")
WHY_SIZE = 4096
MODEL_OK, MODEL_WARNING, MODEL_DISCARD, MODEL_ERROR = range(4)



def compares(*c_names):
    """Mark a test as the differential test of the C functions ``c_names`` (a mark in the source, read by
    test_twins_pairing.py; the test itself is unchanged)."""
    return lambda test: test


def bits(x):
    """The bit pattern of a float: -0.0 and 0.0 differ, every NaN is one pattern (their payloads are not
    computed by either runtime's arithmetic rules)."""
    return "nan" if isinstance(x, float) and math.isnan(x) else struct.pack("<d", x)


def same(a, b):
    """Whether two values, or tuples of them, are bit for bit the same (bools, ints and strings equal)."""
    if isinstance(a, (tuple, list)):
        return isinstance(b, (tuple, list)) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        return isinstance(a, float) and isinstance(b, float) and bits(a) == bits(b)
    return a == b


def structs(config_h):
    """{struct name: [(field, variable name, ctypes type)]} of the Inputs, Outputs and Parameters of config.h."""
    found, fields = {}, []
    for line in config_h.splitlines():
        match = FIELD.match(line)
        if match:
            fields.append((match.group(2), match.group(3), C_TYPES[match.group(1)]))
        elif line.startswith("} ") and line.endswith(";"):
            found[line[2:-1]] = fields
            fields = []
    return found


class NominalModel(ctypes.Structure):
    _fields_ = [(name, ctypes.c_double) for name in ("m_half_r", "ib_half_r", "inv_rm", "b_over_ri", "f_over_r", "b")]


class KinematicLaw(ctypes.Structure):
    _fields_ = [(name, ctypes.c_double) for name in ("vr", "wr", "vr_dot", "wr_dot", "u1", "u2")]


class Reference(ctypes.Structure):
    _fields_ = [(name, ctypes.c_double) for name in ("xd", "yd", "thd", "vd", "wd", "vd_dot", "wd_dot")]


class SampleCheck(ctypes.Structure):
    _fields_ = [("bounds", ctypes.c_double * 5)] + [(name, ctypes.c_double) for name in
                                                   ("sigma1", "sigma2", "sigma3", "beta1", "beta2")]


class MonitorState(ctypes.Structure):
    _fields_ = [("status", ctypes.c_int)] + [(name, ctypes.c_double) for name in (
        "t_band", "saturated_fraction", "sign_fraction", "jitter_square")] + [("chatter", ctypes.c_int),
                                                                           ("speed_square", ctypes.c_double)]


class VelocityGains(ctypes.Structure):
    _fields_ = [(name, ctypes.c_double) for name in ("c_v", "c_w", "lambda1", "lambda2", "k_tanh", "gain_v", "gain_w")]


class Problem(ctypes.Structure):
    _fields_ = [("status", ctypes.c_int), ("why", ctypes.c_char_p), ("n", ctypes.c_size_t)]


class ModelLibrary:
    """A model's twin library built into ``folder`` and loaded, with the structs of its config.h and a model
    entry (:class:`Model`) over its ModelState of ``state_size`` bytes; ``call(name, restype, argtypes, *args)``
    calls one of its functions."""

    def __init__(self, folder, model_name, support, resolver):
        path = native_build.build_twin_library(folder, model_name, {support: (HERE / support).read_bytes()})
        self.lib = ctypes.CDLL(str(path))
        self.resolve = resolver
        layout = structs((Path(folder) / "config.h").read_text())
        self.Parameters, self.Inputs, self.Outputs = (
            type(name, (ctypes.Structure,), {"_fields_": [(field, kind) for field, _, kind in layout[name]],
                                            "variables": [(field, variable) for field, variable, _ in layout[name]]})
            for name in ("Parameters", "Inputs", "Outputs"))
        self.model_state_size = self.call("twin_sizeof_model_state", ctypes.c_size_t, [])
        self._kept = []  # the byte strings a Parameters struct points to live as long as the library
        lib = self.lib
        lib.model_build.argtypes = [ctypes.POINTER(self.Parameters), ctypes.POINTER(ctypes.c_void_p), ctypes.c_char_p,
                                    ctypes.c_size_t]
        lib.model_reset.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_double]
        lib.model_start.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_double, ctypes.POINTER(self.Inputs),
                                    ctypes.c_char_p, ctypes.c_size_t]
        lib.model_step.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                                   ctypes.POINTER(self.Inputs), ctypes.c_char_p, ctypes.c_size_t]
        lib.model_outputs.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.POINTER(self.Outputs)]
        lib.model_free.argtypes = [ctypes.c_void_p]

    def call(self, name, restype, argtypes, *args):
        function = getattr(self.lib, name)
        function.restype, function.argtypes = restype, argtypes
        return function(*args)

    def outputs(self, name, inputs, n_out, restype=None):
        """(result, out1, ...) of a C function of double inputs and ``n_out`` trailing double* outputs; without a
        result (void) just the outputs."""
        out = [ctypes.c_double() for _ in range(n_out)]
        result = self.call(name, restype, [ctypes.c_double] * len(inputs) + [ctypes.POINTER(ctypes.c_double)] * n_out,
                           *inputs, *(ctypes.byref(o) for o in out))
        values = tuple(o.value for o in out)
        return values if restype is None else (result, *values)

    def parameters(self, values):
        """A Parameters struct of the parameter set ``values`` (resolved: every parameter)."""
        p = self.Parameters()
        resolved = self.resolve(values)
        for field, variable in self.Parameters.variables:
            value = resolved[variable]
            if isinstance(value, str):
                value = value.encode()
                self._kept.append(value)
            setattr(p, field, value)
        return p

    def inputs(self, values):
        """An Inputs struct of {variable name: value} (the rest 0)."""
        u = self.Inputs()
        for field, variable in self.Inputs.variables:
            setattr(u, field, values.get(variable, 0.0))
        return u

    def model(self, params, why_size=WHY_SIZE):
        """The model entry of this library built for the parameter set ``params``."""
        return Model(self, params, why_size)


class Model:
    """A model's C code through its model entry (src/model.h): build, reset, start, step, outputs; ``status`` is
    the build's, ``why`` the reason of the last call that gave one."""

    def __init__(self, library, params, why_size=WHY_SIZE):
        self.library, self.why, self.why_size = library, ctypes.create_string_buffer(why_size), why_size
        self.p = library.parameters(params)
        self.constants = ctypes.c_void_p()
        self.state = ctypes.create_string_buffer(library.model_state_size)
        self.status = library.lib.model_build(ctypes.byref(self.p), ctypes.byref(self.constants), self.why, why_size)

    def start(self, t, inputs):
        self.library.lib.model_reset(self.constants, self.state, t)
        return self.library.lib.model_start(self.constants, self.state, t, ctypes.byref(inputs), self.why,
                                            self.why_size)

    def step(self, t, h, inputs):
        return self.library.lib.model_step(self.constants, self.state, t, h, ctypes.byref(inputs), self.why,
                                           self.why_size)

    def outputs(self):
        y = self.library.Outputs()
        self.library.lib.model_outputs(self.constants, self.state, ctypes.byref(y))
        return y

    def free(self):
        self.library.lib.model_free(self.constants)


class Twins(ModelLibrary):
    """The controller's twin library: its model entry and every C twin of fmu_src/native/controller/."""

    def __init__(self, folder):
        super().__init__(folder, "WMRController", "twin_support.c", resolve)
        self.trajectory_size = self.call("twin_sizeof_trajectory", ctypes.c_size_t, [])

    def nominal_model(self, model):
        """The C NominalModel of the Python one's entries."""
        return NominalModel(*(getattr(model, name) for name, _ in NominalModel._fields_))

    def trajectory(self, values):
        """(Trajectory bytes, status, why) of the C from_parameters for the parameter set ``values``; free with
        :meth:`free_trajectory`."""
        trajectory = ctypes.create_string_buffer(self.trajectory_size)
        why = ctypes.create_string_buffer(WHY_SIZE)
        problem = Problem(MODEL_OK, ctypes.cast(why, ctypes.c_char_p), WHY_SIZE)
        p = self.parameters(values)
        self.call("from_parameters", None, [ctypes.c_void_p, ctypes.POINTER(self.Parameters), ctypes.POINTER(Problem)],
                  trajectory, ctypes.byref(p), ctypes.byref(problem))
        return trajectory, problem.status, why.value.decode()

    def free_trajectory(self, trajectory):
        self.call("free_trajectory", None, [ctypes.c_void_p], trajectory)


def plant_library(folder):
    """The plant's twin library: WMRPlant/model.c through its model entry."""
    return ModelLibrary(folder, "WMRPlant", "plant_support.c", resolve_plant)
