"""Gains for a host's sample period (``wmr-cosim tune --step H``): the velocity loop slowed until its bound allows H.

Every condition of the sample-period bound (controller/step_bound.py) depends on the step only
through h times a rate of the velocity loop (h c, h lambda2, h lambda1 k, h K_eps, h K_s, h k_p,
h times the speed limiter's rate) or h^2 times an observer gain. Dividing every rate by rho and
the observer gains by rho^2 therefore multiplies the bound by rho exactly, and leaves the loop's
damping and margins as they were, only rho times slower. :func:`for_step` picks the smallest
rho >= 1 with H <= SAFETY x bound; the kinematic gains are then tuned as usual, simulated at H.
"""

import logging
import math

from wmr_ismc.controller.step_bound import largest_sample_period

log = logging.getLogger(__name__)

SAFETY = 0.9  # the step may be at most this fraction of the bound (the bench measured runs there)
RATES = ("gain.c_v", "gain.c_w", "gain.lambda1", "gain.lambda2", "aux.k_eps", "aux.k_s", "baseline.k_p",
         "limit.speed_rate")  # 1/s (lambda1 enters as lambda1 k with k fixed)
GAINS_PER_SECOND_SQUARED = ("observer.gain_v", "observer.gain_w")  # 1/s2


def slowed(controller, rho):
    """The velocity-loop gains of ``controller`` (a parameter dict) made rho times slower."""
    return {**{name: controller[name] / rho for name in RATES},
            **{name: controller[name] / (rho * rho) for name in GAINS_PER_SECOND_SQUARED}}


def for_step(sc, step):
    """(scenario at communication step ``step``, rho): velocity loop slowed by rho >= 1 so that
    step <= SAFETY x its bound, every step recorded at most, the stop time cut to whole steps."""
    if not (math.isfinite(step) and step > 0.0):
        raise ValueError(f"--step must be a positive number of seconds, got {step!r}")
    bound, label = largest_sample_period(sc.controller)
    rho = max(1.0, step / (SAFETY * bound) * (1.0 + 1e-9))
    controller = slowed(sc.controller, rho) if rho > 1.0 else {}
    stop = math.floor(sc.stop_time / step + 1e-9) * step
    out = sc.replace(step=step, stop_time=stop, record_interval=max(sc.record_interval, step), controller=controller)
    if rho > 1.0:
        log.info("%s: step %g s is beyond %g x the bound %g s (%s): velocity-loop gains slowed by %.4g, bound now %g s",
                 sc.name, step, SAFETY, bound, label, rho, largest_sample_period(out.controller)[0])
    return out, rho
