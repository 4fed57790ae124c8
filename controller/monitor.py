"""The tracking monitor: a robot lost, or never converging, or a command chattering in saturation is said
once per episode, instead of looking like a normal run.

A loop that has lost the robot need not diverge: the plant saturates the torque, the speeds stay bounded,
and the divergence guard (controller/step_bound.py) never fires. The monitor watches the distance to the
path point and the command; it changes nothing the law does.

State    the status (converging: not yet within the band; tracking; lost), the time the distance last entered
         the band, window averages over about WINDOW seconds: the fraction of saturated samples, of samples at
         which a wheel's command changed sign, the mean square change of the command per sample and of the
         measured speeds' change over the most the torque limit allows, and whether a chatter episode is on
Inputs   per sample: its time and interval h, the distance to the path point, the commanded torques (new and
         last), whether they exceed the limit, the measured speeds' change since the last sample over the
         change the torque limit allows in h, and the time from which convergence is due
Output   a warning text when an episode starts; the outputs tracking.lost and command.chatter
Params   monitor.lost_distance, monitor.converge_time (controller/parameters.py)

    converging -> tracking   the distance stays below BAND for HOLD
    tracking   -> lost       the distance exceeds monitor.lost_distance                          (a warning)
    converging -> lost       not tracking monitor.converge_time after convergence is due          (a warning)
    lost       -> tracking   as from converging, so that a later episode warns again
    chatter on               saturated at most samples of the window while the command changes sign at most
                             of them (a warning)
    chatter off              the command changes sign at fewer than CHATTER_OFF of the samples

Standard library only.
"""

from math import exp, sqrt

BAND = 0.01  # m: the settle band of the results (cosim/records/metrics.py)
HOLD = 0.5  # s within the band before the robot counts as tracking
WINDOW = 1.0  # s: time constant of the window averages
CHATTER_ON, CHATTER_OFF = 0.5, 0.1  # fractions of samples at which the command changes sign
SATURATED_MOSTLY = 0.5  # fraction of saturated samples: what "in saturation" means for chatter
SATURATED_OFTEN = 0.3  # fraction of saturated samples above which saturation is the likely cause
NOISY_JITTER = 0.25  # RMS change of the command per sample, over tau_max, above which noise is the likely cause
# RMS change of the measured speeds per sample, over the most the torque limit allows, above which noise is the
# likely cause: the robot cannot change its speeds that fast, so the measurement does (noise or quantisation)
NOISY_SPEEDS = 5.0

CONVERGING, TRACKING, LOST = 0, 1, 2


def window_average(average, value, decay):
    """The exponentially weighted average after one sample (decay = exp(-h / WINDOW))."""
    return decay * average + (1.0 - decay) * value


def sign_changed(tau, tau_last):
    """Whether a wheel's command changed sign since the last sample."""
    return (tau > 0.0 > tau_last) or (tau < 0.0 < tau_last)


def likely_cause(h, step_bound, saturated_fraction, jitter_rms, speed_change_rms, tau_max):
    """What most likely keeps the loop off the path, in words a user acts on."""
    if h > step_bound:
        return (f"the communication step {h:.4g} s exceeds the step bound {step_bound:.4g} s of these gains: "
                "take smaller steps")
    if jitter_rms > NOISY_JITTER * tau_max or speed_change_rms > NOISY_SPEEDS:
        return (f"measurement noise: the measured speeds change from one sample to the next {speed_change_rms:.3g} "
                f"times as fast as the torque limit allows (RMS), the command by {jitter_rms:.3g} N.m RMS (noisy or "
                "quantised speeds or pose)")
    if saturated_fraction > SATURATED_OFTEN:
        return (f"saturation: the command exceeded limit.tau_max at {100.0 * saturated_fraction:.0f} % of the samples "
                "of the last second (a heavier robot, more friction, an actuator lag, or a path faster than the "
                "torque allows)")
    return "a disturbance or a model error beyond what the law rejects"


START = (CONVERGING, -1.0, 0.0, 0.0, 0.0, False, 0.0)  # the state before the first sample (t_band < 0: outside)


def monitor_sample(state, t, h, distance, tau, tau_last, saturated, speed_change, due, step_bound, lost_distance,
                   converge_time, tau_max):
    """(state, warning or None) after the sample at t; h is the interval since the last sample.

    ``state`` is (status, t_band, saturated fraction, sign-change fraction, mean square command change, chatter,
    mean square speed change); ``tau``, ``tau_last``: the commanded (right, left) torques now and at the last
    sample; ``speed_change``: the larger of the measured speeds' changes since the last sample, each over the most
    the torque limit allows in h; ``due``: the time from which the robot should be on the path (its start, or the
    end of its planned join)."""
    status, t_band, saturated_fraction, sign_fraction, jitter_square, chatter, speed_square = state
    decay = exp(-h / WINDOW)
    flipped = sign_changed(tau[0], tau_last[0]) or sign_changed(tau[1], tau_last[1])
    change = max(abs(tau[0] - tau_last[0]), abs(tau[1] - tau_last[1]))
    saturated_fraction = window_average(saturated_fraction, 1.0 if saturated else 0.0, decay)
    sign_fraction = window_average(sign_fraction, 1.0 if flipped else 0.0, decay)
    jitter_square = window_average(jitter_square, change * change, decay)
    speed_square = window_average(speed_square, speed_change * speed_change, decay)
    messages = []
    if distance < BAND:
        if t_band < 0.0:
            t_band = t
        if status != TRACKING and t - t_band >= HOLD:
            status = TRACKING
    else:
        t_band = -1.0
        if status == TRACKING and distance > lost_distance:
            status = LOST
            messages.append(f"t = {t:.2f} s: the robot is {distance:.3g} m from the path after it tracked it within "
                            f"{BAND:g} m")
        elif status == CONVERGING and t - due > converge_time:
            status = LOST
            messages.append(f"t = {t:.2f} s: the robot has not come within {BAND:g} m of the path {converge_time:g} s "
                            f"after it was due to ({distance:.3g} m away)")
    if not chatter and sign_fraction > CHATTER_ON and saturated_fraction > SATURATED_MOSTLY:
        chatter = True
        messages.append(f"t = {t:.2f} s: the torque command chatters in saturation, changing sign at "
                        f"{100.0 * sign_fraction:.0f} % of the samples")
    elif chatter and sign_fraction < CHATTER_OFF:
        chatter = False
    state = status, t_band, saturated_fraction, sign_fraction, jitter_square, chatter, speed_square
    if not messages:
        return state, None
    cause = likely_cause(h, step_bound, saturated_fraction, sqrt(jitter_square), sqrt(speed_square), tau_max)
    return state, "; ".join(messages) + f"; likely cause: {cause}"
