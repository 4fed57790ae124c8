"""WMRReference: a reference trajectory as an FMI 2.0 co-simulation slave, the controller's desired.* inputs.

build.py copies this file into the bundled copy of the ``controller`` package inside the FMU
(``resources/wmr_reference_<hash>/fmu_slave.py``), so ``.`` below is always the bundled library.

Semantics: in initialisation mode the outputs read as the sample at the start time of the parameters set
so far (hosts such as ecos pass them before any exitInitializationMode); exitInitializationMode builds the trajectory of the ``trajectory.*`` parameters (the
same code as the controller's internal reference: circle, figure-eight, line, or the fit of a CSV
file) and samples it at the start time; ``doStep(t, h)`` samples it at t + h. Stepped before the
controller, it gives the controller at each sample the reference its internal trajectory would.

The template for a planner of your own: keep the outputs (their names connect to the controller's
inputs) and replace :class:`~.trajectories.Generator` in ``_build`` by an object whose ``sample(t)``
sets the seven attributes of ``trajectories.SIGNALS``; its parameters go into ``parameter_table``.
"""

import os
from operator import attrgetter

from pythonfmu import Fmi2Causality, Fmi2Variability, Real

from ._slave_base import AdapterSlave
from .parameters import PARAMETERS, check_value
from .trajectories import SIGNALS, Generator


class WMRReference(AdapterSlave):
    """Reference trajectory (circle, figure-eight, line or a CSV fit) as the controller's desired.* inputs."""

    description = ("Reference trajectory for WMRController (circle, figure-eight, line or the fit of a CSV path) "
                   "as its desired.* inputs: the template for a planner")
    parameter_table = tuple(p for p in PARAMETERS if p.name.startswith("trajectory."))
    input_table = ()
    check_parameter = staticmethod(check_value)
    output_getter = staticmethod(attrgetter)

    def _register_outputs(self):
        self._output_keys = {}  # valueReference -> attribute, for the fast fmi2GetReal
        for name, attribute, _, description, _ in SIGNALS:
            vr = self._add(Real, name, description, Fmi2Causality.output, Fmi2Variability.discrete,
                           lambda a=attribute: getattr(self._model, a))
            self._output_keys[vr] = attribute

    def _output_source(self, keys):
        return lambda: self._model

    def _build(self, params):
        try:
            return Generator(params)
        except (OSError, ValueError) as error:
            if params.get("trajectory.kind") == "csv":
                raise ValueError(f"{error} (trajectory.file = {params['trajectory.file']!r}; a relative path "
                                 f"is relative to the host's working directory {os.getcwd()!r})") from None
            raise

    outputs_in_initialization = True

    def _preview(self, model, start_time):
        model.reset(start_time)

    def _start(self, model, start_time):
        model.sample(start_time)

    def _step(self, t, h):
        self._model.sample(t + h)
