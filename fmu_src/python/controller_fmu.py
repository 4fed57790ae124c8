"""WMRController: the paper's controller as an FMI 2.0 co-simulation slave.

build.py copies this file into the bundled copy of the ``controller`` package inside the FMU
(``resources/wmr_controller_<hash>/fmu_slave.py``), so ``.`` below is always the bundled
library, never a ``controller`` package that the host happens to have installed. It is not
importable from the source tree for the same reason.

Semantics: exitInitializationMode builds the controller from the parameters and takes the
first sample at the start time from the current inputs; ``doStep(t, h)`` takes the sample at
t + h from the inputs set before the call. Outputs therefore never depend directly on the
inputs within a communication point.
"""

import os
from operator import attrgetter

from pythonfmu import Boolean, Fmi2Causality, Fmi2Variability, Real

from . import INPUTS, OUTPUTS, make_controller
from ._slave_base import AdapterSlave, WarningRefused
from .parameters import PARAMETERS, check_value
from .step_bound import Diverged


class WMRController(AdapterSlave):
    """Integral sliding mode controller with disturbance observer and anti-saturation (FMI 2.0 CS)."""

    description = ("Integral sliding mode control of a wheeled mobile robot with disturbance observer "
                   "and auxiliary anti-saturation system, sampled once per communication point")
    parameter_table = PARAMETERS
    input_table = tuple((s.name, s.description) for s in INPUTS)
    input_starts = tuple(s.start for s in INPUTS)
    check_parameter = staticmethod(check_value)
    output_getter = staticmethod(attrgetter)
    discards = (Diverged, WarningRefused)

    def _register_outputs(self):
        self._output_keys = {}  # valueReference -> attribute of a Real output, for the fast fmi2GetReal
        for signal in OUTPUTS:
            kind = Boolean if signal.name == "saturated" else Real
            # the outputs are piecewise constant: they change only when a sample is taken
            vr = self._add(kind, signal.name, signal.description, Fmi2Causality.output, Fmi2Variability.discrete,
                           lambda a=signal.attribute: getattr(self._model, a))
            if kind is Real:
                self._output_keys[vr] = signal.attribute

    def _output_source(self, keys):
        return lambda: self._model

    def _build(self, params):
        try:
            return make_controller(params)
        except (OSError, ValueError) as error:
            if params.get("trajectory.kind") == "csv":
                raise ValueError(f"{error} (trajectory.file = {params['trajectory.file']!r}; a relative path "
                                 f"is relative to the host's working directory {os.getcwd()!r})") from None
            raise

    def _start(self, model, start_time):
        model.sample(start_time, *self._inputs)
        if model.warnings:
            self._warn(model.warnings, refuse=model.params["fmi.warning_status"] == "discard")

    def _step(self, t, h):
        model = self._model
        model.sample(t + h, *self._inputs)
        if model.warnings:
            self._warn(model.warnings, refuse=model.params["fmi.warning_status"] == "discard")
