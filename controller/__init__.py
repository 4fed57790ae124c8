"""The paper's controller as a library: reference trajectories, the kinematic law (13)-(19),
the integral sliding mode law with disturbance observer and auxiliary anti-saturation system,
a Kanayama baseline, and the parameter check of conditions (19) and (25)."""

from .parameters import DEFAULTS, PARAMETERS
from .sampled import INPUTS, OUTPUTS, ISMCController, KanayamaController, make_controller

__all__ = ["DEFAULTS", "INPUTS", "OUTPUTS", "PARAMETERS", "ISMCController", "KanayamaController", "make_controller"]
