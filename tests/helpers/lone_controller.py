"""A lone controller, as an importer runs the FMU alone: its inputs stay 0 and its integrators wind up."""

from wmr_ismc.controller import make_controller
from wmr_ismc.controller.step_bound import Diverged


def divergence_start(h, limit=5.0):
    """The time at which the library's lone controller starts the step of ``h`` it diverges in."""
    controller, t = make_controller(), 0.0
    controller.sample(t, 0.0, 0.0, 0.0, 0.0, 0.0)
    while t < limit:
        try:
            controller.sample(t + h, 0.0, 0.0, 0.0, 0.0, 0.0)
        except Diverged:
            return t
        t += h
    raise AssertionError(f"the lone controller did not diverge in {limit:g} s")
