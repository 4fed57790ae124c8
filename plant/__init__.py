"""Differential-drive wheeled mobile robot: dynamics (5), torque saturation (34), disturbances."""

from .dynamics import derivatives, disturbance, saturate
from .parameters import DEFAULTS, PARAMETERS
from .robot import INPUTS, OUTPUTS, STATE_NAMES, Robot

__all__ = ["DEFAULTS", "INPUTS", "OUTPUTS", "PARAMETERS", "Robot", "STATE_NAMES", "derivatives", "disturbance", "saturate"]
