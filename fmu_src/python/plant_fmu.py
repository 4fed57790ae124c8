"""WMRPlant: the differential-drive robot with saturated wheel torques as an FMI 2.0 CS slave.

build.py copies this file into the bundled copy of the ``plant`` package inside the FMU
(``resources/wmr_plant_<hash>/fmu_slave.py``), so ``.`` below is always the bundled library,
never a host-installed ``plant``. It is not importable from the source tree for that reason.

Semantics: in initialisation mode the outputs read as the initial state and measurement of the parameters
set so far (a Jacobi master passes them to the controller before either leaves initialisation mode);
exitInitializationMode resets the robot to its initial state at the start time;
``doStep(t, h)`` integrates [t, t + h] with the torque inputs held. The outputs are the measurement
and the state at the end of the step, so they never depend directly on the inputs.
"""

import math
from math import ceil
from operator import itemgetter

from pythonfmu import Fmi2Causality, Fmi2Variability, Real

from . import INPUTS, OUTPUTS, Robot
from ._slave_base import AdapterSlave
from .parameters import PARAMETERS, check_value

# held over the step, so piecewise constant in time
PIECEWISE_CONSTANT = ("tau_applied.right", "tau_applied.left")
# the indices of Robot.outputs() that are computed on demand (the disturbance now); the others are stored
# after each step
COMPUTED = tuple(i for i, s in enumerate(OUTPUTS) if s.name.startswith("disturbance."))
# RK4 substeps one fmi2DoStep may take (about 3 s of work): the robot cuts a step into
# ceil(h / solver.max_step) substeps, so a huge step or a tiny max_step would otherwise hang the host
MAX_SUBSTEPS = 1_000_000


class WMRPlant(AdapterSlave):
    """Differential-drive wheeled mobile robot, dynamics (5), torque saturation (34), disturbances."""

    description = ("Differential-drive wheeled mobile robot with wheel-torque saturation and the paper's "
                   "disturbances, integrated with RK4")
    parameter_table = PARAMETERS
    input_table = tuple((s.name, s.description) for s in INPUTS)
    check_parameter = staticmethod(check_value)
    output_getter = staticmethod(itemgetter)

    def _register_outputs(self):
        self._outputs = self._stored_outputs(self._model)
        self._output_keys = {}  # valueReference -> index in Robot.outputs(), for the fast fmi2GetReal
        for index, signal in enumerate(OUTPUTS):
            variability = Fmi2Variability.discrete if signal.name in PIECEWISE_CONSTANT else Fmi2Variability.continuous
            vr = self._add(Real, signal.name, signal.description, Fmi2Causality.output, variability,
                           lambda i=index: (self._model.outputs() if i in COMPUTED else self._outputs)[i])
            self._output_keys[vr] = index

    def _output_source(self, keys):
        if any(key in COMPUTED for key in keys):  # the disturbance, evaluated only when asked for
            return self._model.outputs
        return lambda: self._outputs

    def _build(self, params):
        return Robot(params)

    outputs_in_initialization = True  # the initial state of the parameters set so far

    def _start(self, model, start_time):
        model.reset(time=start_time)
        self._outputs = self._stored_outputs(model)

    _preview = _start

    def _step(self, t, h):
        if h > MAX_SUBSTEPS * self._model.max_step and ceil(h / self._model.max_step) > MAX_SUBSTEPS:
            raise ValueError(f"communicationStepSize = {h!r} s needs more than {MAX_SUBSTEPS} RK4 substeps of "
                             f"solver.max_step = {self._model.max_step!r} s: take smaller steps")
        self._model.step(t, h, *self._inputs)
        self._outputs = self._stored_outputs(self._model)

    def _restore_model(self, state):
        self._model.set_state(state)
        self._outputs = self._stored_outputs(self._model)

    @staticmethod
    def _stored_outputs(model):
        # the outputs of Robot.outputs(), kept once per step for every getter, except the disturbance (NaN
        # here, never read from this tuple): it costs four trigonometric calls and a master reads it only when
        # recording
        return model.outputs((math.nan,) * len(COMPUTED))
