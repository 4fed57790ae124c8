"""What the robot measures: wheel encoders, the speeds a motor driver derives from them, noise, delay.

Inputs    the true state (x, y, theta, v, w) and wheel angles (phi_R, phi_L) at the end of a step
Outputs   one measurement: pose (x, y, theta), speeds (v, w), encoder angles (phi_R, phi_L)
Parameters (plant/parameters.py) sensor.counts_per_rev N, sensor.wheel_radius r_a, sensor.half_track b_a,
          noise.x ... noise.w (standard deviations), noise.seed, delay.steps d

Equations as implemented (r, b: the true wheel radius and half track; docs/derivation.md section 1)::

    q = 2 pi / N                                       (one count, rad)
    n_i = floor(phi_i / q)                             (counts; floor: towards -inf, so -0.3 q is count -1)
    encoder_i = n_i q
    omega_i = (n_i - n_i,prev) q / h                   (the counts differenced over the last step of length h)
    v_m = (r_a / 2) (omega_R + omega_L),   w_m = (r_a / (2 b_a)) (omega_R - omega_L)
    N = 0 (ideal encoders): encoder_i = phi_i,  v_m = (r_a / r) v,  w_m = (r_a b / (r b_a)) w
    pose_m = pose + sigma z,   (v_m, w_m) += sigma z,  z ~ N(0, 1) drawn in the order x, y, theta, v, w
    every measured output at step k is the measurement of step k - d (the first one's before step d)

Before the first step there are no counts to difference: the speeds are then the exact ones as the
encoders' geometry reads them (the formula of N = 0). The counts at the end of a step are part of the
state, so a restored state differences against what it saved.

Noise: splitmix64 (a 64-bit counter through a bijective mixer), its top 53 bits as an exact double in
[0, 1), and the Box-Muller transform z = sqrt(-2 ln u1) cos(2 pi u2) with u1 in (0, 1]: integer
arithmetic and sqrt, log and cos only, so the C twin (WMRPlant/model.c) draws the same numbers from the
same seed on any platform whose libm both runtimes share. Only the standard library is used.
"""

from math import cos, floor, log, pi, sqrt

TWO_PI = 2.0 * pi
MASK64 = (1 << 64) - 1
GOLDEN_GAMMA = 0x9E3779B97F4A7C15  # splitmix64's increment: 2^64 / the golden ratio, odd
MIX1, MIX2 = 0xBF58476D1CE4E5B9, 0x94D049BB133111EB
UNIT = 2.0 ** -53  # one step of a 53-bit fraction: (bits >> 11) * UNIT is exact


def splitmix64(state):
    """(next state, 64 random bits) of splitmix64."""
    state = (state + GOLDEN_GAMMA) & MASK64
    z = state
    z = ((z ^ (z >> 30)) * MIX1) & MASK64
    z = ((z ^ (z >> 27)) * MIX2) & MASK64
    return state, z ^ (z >> 31)


def uniform(state):
    """(next state, u in [0, 1)): the top 53 bits of splitmix64, exactly."""
    state, bits = splitmix64(state)
    return state, (bits >> 11) * UNIT


def gaussian(state):
    """(next state, z ~ N(0, 1)): Box-Muller from two uniforms, its cosine branch."""
    state, u = uniform(state)
    state, u2 = uniform(state)
    return state, sqrt(-2.0 * log(1.0 - u)) * cos(TWO_PI * u2)


def counts(angle, count):
    """The encoder's count of a wheel at ``angle`` (rad), one count being ``count`` rad, as a float."""
    return float(floor(angle / count))


class Sensors:
    """Constants of the measurement, computed once from the plant parameters."""

    __slots__ = ("count", "speed_v", "speed_w", "half_ra", "half_ra_over_ba", "sigma", "noisy", "delay")

    def __init__(self, params):
        cpr = params["sensor.counts_per_rev"]
        r, b = params["robot.wheel_radius"], params["robot.half_track"]
        ra, ba = params["sensor.wheel_radius"], params["sensor.half_track"]
        self.count = TWO_PI / cpr if cpr else 0.0  # 0: ideal encoders
        # the exact speeds read with the assumed geometry: both factors are 1.0 exactly where it is the true one
        self.speed_v = ra / r
        self.speed_w = (ra * b) / (r * ba)
        self.half_ra = 0.5 * ra
        self.half_ra_over_ba = 0.5 * ra / ba
        self.sigma = tuple(params[f"noise.{name}"] for name in ("x", "y", "theta", "v", "w"))
        self.noisy = any(self.sigma)
        self.delay = params["delay.steps"]


def measure(sensors, state, wheel_angles, previous_counts, h, rng):
    """One measurement (x, y, theta, v, w, encoder_R, encoder_L) and the (counts, rng) it leaves.

    ``h`` is the length of the step that ended now, None before the first step (no counts to difference).
    """
    x, y, th, v, w = state
    phi_r, phi_l = wheel_angles
    q = sensors.count
    if q:
        n_r, n_l = counts(phi_r, q), counts(phi_l, q)
        encoder_r, encoder_l = n_r * q, n_l * q
        if h is None:
            v_m, w_m = sensors.speed_v * v, sensors.speed_w * w
        else:
            omega_r = (n_r - previous_counts[0]) * q / h
            omega_l = (n_l - previous_counts[1]) * q / h
            v_m = sensors.half_ra * (omega_r + omega_l)
            w_m = sensors.half_ra_over_ba * (omega_r - omega_l)
        previous_counts = (n_r, n_l)
    else:
        encoder_r, encoder_l = phi_r, phi_l
        v_m, w_m = sensors.speed_v * v, sensors.speed_w * w
    measured = [x, y, th, v_m, w_m]
    if sensors.noisy:
        for i, sigma in enumerate(sensors.sigma):
            rng, z = gaussian(rng)
            measured[i] += sigma * z
    return (*measured, encoder_r, encoder_l), previous_counts, rng
