"""The paper's controller as a library: reference trajectories, the kinematic law (13)-(19),
the integral sliding mode law with disturbance observer and auxiliary anti-saturation system,
one unit per law (the paper's, the default damped law, a Kanayama baseline), and the parameter
check of conditions (19) and (25)."""

from .baseline_law import BaselineLaw
from .damped_law import DampedLaw
from .paper_law import PaperLaw
from .parameters import DEFAULTS, PARAMETERS, resolve
from .sampled import INPUTS, OUTPUTS

LAW_CLASSES = {"damped": DampedLaw, "paper": PaperLaw, "baseline": BaselineLaw}


def make_controller(params=None):
    """The controller of the law that ``params['law']`` names."""
    return LAW_CLASSES[resolve(params)["law"]](params)


__all__ = ["DEFAULTS", "INPUTS", "OUTPUTS", "PARAMETERS", "LAW_CLASSES", "BaselineLaw", "DampedLaw", "PaperLaw",
           "make_controller"]
