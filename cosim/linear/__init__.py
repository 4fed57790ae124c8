"""Linear analysis of the loop with python-control, checked against the co-simulated FMUs.

``loop`` builds the operating point and gains of a scenario (:func:`loop_model`); the models
are ``channel`` (hand-built, one velocity channel), ``two_wheel`` (named-signal interconnect),
``nonlinear`` (the library's own functions, linearised) and ``whole_loop`` (the kinematic law
closed through the error dynamics), each loop wired once and sampled at any step by ``sampled``;
``merit`` computes poles, margins, bandwidth and step limits; ``checks`` compares with the
nonlinear loop in process or through the FMUs; ``summary`` puts every number into one dict,
``figures`` and ``report`` write report.md, linear.json and the PNGs. Derivations: docs/linear-analysis.md.

May import: python-control, numpy, scipy, matplotlib, ``engine`` (to co-simulate),
``config``, ``controller``, ``plant``.
"""

from .channel import channel_closed_loop, channel_loop_gain
from .checks import (
                     check_scenario,
                     fmu_backend,
                     frequency_check,
                     has_whole_loop,
                     inprocess_backend,
                     stability_check,
                     step_check,
)
from .loop import CHANNELS, LOOP_INPUTS, LOOP_OUTPUTS, WHEELS, LoopModel, loop_model
from .merit import (
                     analytic_poles,
                     closed_loop_poles,
                     largest_stable_step,
                     largest_step_meeting_floors,
                     mimo_merits,
                     siso_merits,
                     step_metrics,
)
from .nonlinear import linearized_loop, nonlinear_loop
from .two_wheel import channel_transform, mimo_closed_loop, mimo_loop_gain
from .whole_loop import full_closed_loop, full_largest_stable_step, full_loop_gain

__all__ = [
    "CHANNELS", "LOOP_INPUTS", "LOOP_OUTPUTS", "LoopModel", "WHEELS", "analytic_poles", "channel_closed_loop",
    "channel_loop_gain", "channel_transform", "check_scenario", "closed_loop_poles", "fmu_backend",
    "frequency_check", "full_closed_loop", "full_largest_stable_step", "full_loop_gain", "has_whole_loop",
    "inprocess_backend", "largest_stable_step", "largest_step_meeting_floors", "linearized_loop", "loop_model",
    "mimo_closed_loop", "mimo_loop_gain", "mimo_merits", "nonlinear_loop", "siso_merits", "stability_check",
    "step_check", "step_metrics"
]
