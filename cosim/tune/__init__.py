"""Gain tuning: the kinematic gains for a scenario's trajectory and limits (``wmr-cosim tune``).

``search`` holds the rule (candidates that meet (25) with margin, ranked by a simulation of the
scenario under its torque limit) and the before/after table; ``verify`` runs it, checks before
and after through an engine (the FMUs by default) and writes the tuned scenario. May import: ``linear`` (the
kinematic modes), ``engine`` (to simulate), ``results``, ``config``, ``controller``, ``plant``.
"""
