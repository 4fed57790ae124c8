"""The in-process closed loop: the library controller and plant, no FMU in between.

This is the reference that the FMU co-simulation must reproduce. At each communication point
t_k = k h the controller samples what the plant measures (its pose.* and velocity.* outputs, which a real
robot's effects may make differ from the truth), then the plant integrates [t_k, t_k+1]
with the commanded torque held, which is the Gauss-Seidel plant-then-controller ordering of
the co-simulation master (the controller's doStep samples at its end point).
"""

import logging
import time

from wmr_ismc.controller import OUTPUTS as CONTROLLER_OUTPUTS
from wmr_ismc.controller import make_controller
from wmr_ismc.plant import OUTPUTS as PLANT_OUTPUTS
from wmr_ismc.plant import Robot

from .errors import RunError

log = logging.getLogger(__name__)
RECORDED = tuple(s.name for s in PLANT_OUTPUTS) + tuple(s.name for s in CONTROLLER_OUTPUTS)


def run(scenario, on_row=None, progress=None):
    """Simulate ``scenario`` in process.

    Parameters
    ----------
    scenario : cosim.config.scenario.Scenario
    on_row : callable(time, values), optional
        Receives every recorded row, values in the order of :data:`RECORDED`.
    progress : callable(steps_done), optional
        Called about a hundred times during the run.

    Returns
    -------
    float
        Wall-clock time of the loop in seconds.
    """
    ctrl = make_controller(scenario.controller)
    robot = Robot(scenario.plant)
    attributes = tuple(s.attribute for s in CONTROLLER_OUTPUTS)
    h, steps, every = scenario.step, scenario.steps, scenario.record_every
    report_every = max(1, steps // 100)
    start = time.perf_counter()
    t = 0.0
    try:
        ctrl.sample(t, *robot.measured())
        _log_warnings(ctrl)
        for k in range(steps + 1):
            t = k * h
            if on_row is not None and (k % every == 0 or k == steps):
                on_row(t, robot.outputs() + tuple(getattr(ctrl, a) for a in attributes))
            if k == steps:
                break
            robot.step(t, h, ctrl.tau_r, ctrl.tau_l)
            ctrl.sample(t + h, *robot.measured())  # as the master: doStep(t_k, h) samples at t_k + h
            if ctrl.warnings:
                _log_warnings(ctrl)
            if progress is not None and k % report_every == 0:
                progress(k)
    except ValueError as error:
        raise RunError(f"in-process run of {scenario.name!r} failed at t = {t:.6g} s: {error}", t) from error
    return time.perf_counter() - start


def _log_warnings(ctrl):
    """The controller's warnings as an FMU would log them (a step above its bound, the robot lost), once each."""
    for message in ctrl.warnings:
        log.warning("controller: %s", message)
    ctrl.warnings.clear()
