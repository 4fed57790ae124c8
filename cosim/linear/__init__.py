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

import importlib

# name -> submodule: loaded at the first use of the name (PEP 562), so that importing one submodule
# (the tune command imports kinematic_modes at the CLI's start) does not load python-control
_EXPORTS = {
    **dict.fromkeys(("channel_closed_loop", "channel_loop_gain"), "channel"),
    **dict.fromkeys(("check_scenario", "fmu_backend", "frequency_check", "has_whole_loop", "inprocess_backend",
                     "stability_check", "step_check"), "checks"),
    **dict.fromkeys(("CHANNELS", "LOOP_INPUTS", "LOOP_OUTPUTS", "WHEELS", "LoopModel", "loop_model"), "loop"),
    **dict.fromkeys(("analytic_poles", "closed_loop_poles", "largest_stable_step", "largest_step_meeting_floors",
                     "mimo_merits", "siso_merits", "step_metrics"), "merit"),
    **dict.fromkeys(("linearized_loop", "nonlinear_loop"), "nonlinear"),
    **dict.fromkeys(("channel_transform", "mimo_closed_loop", "mimo_loop_gain"), "two_wheel"),
    **dict.fromkeys(("full_closed_loop", "full_largest_stable_step", "full_loop_gain"), "whole_loop"),
}
__all__ = tuple(_EXPORTS)


def __getattr__(name):
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
