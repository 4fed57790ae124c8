"""The largest sample period the gains tolerate under the torque limit, and when a loop has diverged.

The controller samples once per communication step h (the host's step). docs/derivation.md,
"The largest sample period", derives the bound; in short, per velocity channel j (v, w), with the
nominal plant, kappa = lambda1 k the largest slope of the tanh term, alpha = exp(-K_eps h) and
beta = (1 - alpha)/K_eps, every mode of the sampled loop must be absolutely stable:

    reaching/observer   s+ = (1 - h lambda2) s - h psi(s) + h delta,  delta+ = delta - h L s,
                        psi = lambda1 tanh(k s) in the sector [0, kappa]: the circle criterion
                        (closed form below), or h < 2/(lambda2 + kappa) without the observer
    velocity error      e+ = (1 - h c) e + ...:                        h < 2/c
    integrators held    e+ = e + h theta u, u = -(c + lambda2 + kappa) e, theta in [0, 1] the
    (saturated)         slope of the saturation:                        h < 2/(c + lambda2 + kappa)
    auxiliary system    deep in saturation eps+ = (alpha - beta K_s) eps + ...: alpha - beta K_s > -1,
                        h < ln((K_s + K_eps)/(K_s - K_eps))/K_eps if K_s > K_eps
    speed limiter       v_max - v+ >= (1 - h rate)(v_max - v) must not overshoot (damped law): h <= 1/rate
    baseline            e+ = (1 - h theta k_p) e:                       h < 2/k_p

The bound is the smallest of these; the FMU computes it at initialisation (its C twin is
largest_sample_period in fmu_src/native/controller/step_bound.c, same operations in the same order).

A loop that diverges anyway is told apart from a legitimate transient by bounds that follow from
the limits: the measured speeds within twice the larger of the speed limit and the start speed,
and the commanded torque within what the law commands at those speeds with the virtual
velocities and accelerations at their limits (25), all at the linear slope of the reaching term.
Standard library only.
"""

from math import exp, inf, log

from .parameters import velocity_gains



class Diverged(ValueError):
    """A sample whose speeds or command are beyond the divergence limits: the host should stop (fmi2Discard)."""


SCAN_LOW, SCAN_HIGH, SCAN_POINTS = 1e-6, 10.0, 200  # s: the geometric scan that brackets each bound
BISECTIONS = 60
SPEED_FACTOR = 2.0  # a robot faster than twice its speed limit (or its start speed) has left the law's envelope


def circle_criterion(h, lambda2, kappa, gain):
    """Whether the sampled reaching/observer loop of a channel is absolutely stable at step h.

    Linear part from psi to s: G(z) = h (z - 1)/D(z), D(z) = z^2 - (2 - p) z + 1 - p + r with
    p = h lambda2, r = h^2 L. The circle criterion for the sector [0, kappa]: D is Schur stable and
    1 + kappa Re G(e^{j w}) > 0 for every w, i.e. |D|^2 + kappa Re(N conj D) > 0. With y = 1 - cos w
    in [0, 2] that is the quadratic f(y) = a y^2 - m y + r^2, a = 4 (1 - p + r) - 2 q, q = h kappa,
    m = r (4 + 2 p + q) - 2 p (p + q), written so that no term cancels as h -> 0;
    f(2) = (4 - 2 p + r)(4 - 2 p + r - 2 q).
    """
    p, r, q = h * lambda2, h * h * gain, h * kappa
    if not (r < p and 4.0 - 2.0 * p + r > 0.0):  # Jury: D(1) = r > 0, D(-1) > 0, D(0) = 1 - p + r < 1
        return False
    if not 4.0 - 2.0 * p + r - 2.0 * q > 0.0:  # f(2) > 0: w = pi
        return False
    a = 4.0 * (1.0 - p + r) - 2.0 * q
    m = r * (4.0 + 2.0 * p + q) - 2.0 * p * (p + q)
    if a > 0.0 and 0.0 < m < 4.0 * a and not 4.0 * a * r * r > m * m:  # the minimum inside (0, 2)
        return False
    return True


def largest_passing(passes):
    """The largest h where ``passes`` first fails on a geometric scan, refined by bisection (inf if never)."""
    ratio = exp(log(SCAN_HIGH / SCAN_LOW) / (SCAN_POINTS - 1))
    low, high = 0.0, SCAN_LOW
    for _ in range(SCAN_POINTS):
        if not passes(high):
            break
        low, high = high, high * ratio
    else:
        return inf
    for _ in range(BISECTIONS):
        mid = 0.5 * (low + high)
        if passes(mid):
            low = mid
        else:
            high = mid
    return low


def reaching_bound(lambda2, kappa, gain, use_observer):
    """Largest h of the reaching/observer loop of one channel (circle criterion; scalar without the observer)."""
    if not use_observer:
        return 2.0 / (lambda2 + kappa)
    return largest_passing(lambda h: circle_criterion(h, lambda2, kappa, gain))


def auxiliary_bound(k_eps, k_s):
    """Largest h at which the back-calculation of (35) stays stable deep in saturation: exp(-K_eps h) (1 + K_s/K_eps) > K_s/K_eps - 1."""
    if k_s <= k_eps:
        return inf
    return log((k_s + k_eps) / (k_s - k_eps)) / k_eps


def sample_period_terms(p):
    """Each condition's own largest sample period, as (label, seconds), for checked parameters ``p``."""
    law = p["law"]
    if law == "baseline":
        return [("computed-torque velocity loop, 2/k_p", 2.0 / p["baseline.k_p"])]
    c_v, c_w, lambda1, lambda2, k_tanh, gain_v, gain_w = velocity_gains(p)
    kappa = lambda1 * k_tanh
    terms = []
    for channel, c, gain in (("v", c_v, gain_v), ("w", c_w, gain_w)):
        terms.append((f"reaching term and observer, channel {channel} (circle criterion)",
                      reaching_bound(lambda2, kappa, gain, p["switch.observer"])))
        terms.append((f"integral weight c_{channel}, 2/c", 2.0 / c))
        terms.append((f"integrators held under saturation, channel {channel}, 2/(c + lambda2 + lambda1 k)",
                      2.0 / (c + lambda2 + kappa)))
    if p["switch.aux"]:
        terms.append(("auxiliary system in saturation, ln((K_s + K_eps)/(K_s - K_eps))/K_eps",
                      auxiliary_bound(p["aux.k_eps"], p["aux.k_s"])))
    if law == "damped":
        terms.append(("speed limiter, 1/limit.speed_rate", 1.0 / p["limit.speed_rate"]))
    return terms


def largest_sample_period(p):
    """(h, label): the largest sample period for checked controller parameters ``p`` and the condition that sets it."""
    best, label = inf, "none"
    for name, h in sample_period_terms(p):
        if h < best:
            best, label = h, name
    return best, label


def divergence_scale(p):
    """(v_max, w_max, a_v, a_w, g_v, g_w) of checked controller parameters ``p``: the speed and acceleration limits
    and the law's gain from velocity error to acceleration (c + lambda2 + lambda1 k, or k_p of the baseline)."""
    if p["law"] == "baseline":
        g_v = g_w = p["baseline.k_p"]
    else:
        c_v, c_w, lambda1, lambda2, k_tanh, _, _ = velocity_gains(p)
        g_v, g_w = c_v + lambda2 + lambda1 * k_tanh, c_w + lambda2 + lambda1 * k_tanh
    return p["limit.v_max"], p["limit.w_max"], p["limit.a_v"], p["limit.a_w"], g_v, g_w


def divergence_limits(scale, model, tau_max, v0, w0):
    """(V, W, T): beyond |v| > V, |w| > W or a commanded wheel torque |tau| > T the loop has diverged.

    V = 2 max(v_max, |v0|), W = 2 max(w_max, |w0|); T is the torque the law commands at those
    speeds: Mbar (a + G (nu_lim + nu_max)) + Vbar nu_lim + tau_max per wheel, with a = (a_v, a_w)
    the acceleration limits of (25) and G the law's gain (:func:`divergence_scale`); ``model`` is the
    NominalModel.
    """
    v_max, w_max, a_v_max, a_w_max, g_v, g_w = scale
    v_lim = SPEED_FACTOR * max(v_max, abs(v0))
    w_lim = SPEED_FACTOR * max(w_max, abs(w0))
    a_v = a_v_max + g_v * (v_lim + v_max)
    a_w = a_w_max + g_w * (w_lim + w_max)
    tau = model.m_half_r * a_v + model.ib_half_r * a_w + model.f_over_r * (v_lim + model.b * w_lim) + tau_max
    return v_lim, w_lim, tau


def rounded_down(x):
    """x > 0 with four significant digits, rounded down where rounding to the nearest would pass it: a bound a
    person can read and keep to."""
    text = f"{x:.4g}"
    if float(text) <= x:
        return text
    mantissa, _, exponent = f"{x:.3e}".partition("e")
    digits, exponent = int(mantissa.replace(".", "")) - 1, int(exponent) - 3
    if digits < 1000:  # 1000e-5 rounded down is 9999e-6, not 999e-5
        digits, exponent = 9999, exponent - 1
    return f"{float(f'{digits}e{exponent}'):.4g}"


# the words of the step warning by which a host or a test tells it from the controller's other warnings
STEP_WARNING = "the largest sample period these gains tolerate"


def step_warning(h, bound, label):
    """What the controller tells the host, once, about a step beyond the bound."""
    limit = rounded_down(bound)
    return (f"communication step h = {h:.4g} s exceeds {limit} s, {STEP_WARNING} "
            f"under the torque limit (set by the {label}; docs/derivation.md, 'The largest sample "
            f"period'): the loop may diverge. Use a step <= {limit} s, or gains made for this step: "
            f"`wmr-cosim tune --step {h:.4g}`")


def divergence_reason(t, what, value, limit, h, bound):
    """Why a sample is refused as diverged, with the likely cause."""
    if h is not None and h > bound:
        cause = (f"the communication step h = {h:.4g} s exceeds the largest sample period {rounded_down(bound)} s "
                 f"(use a smaller step, or `wmr-cosim tune --step {h:.4g}`)")
    else:
        cause = ("the plant does not follow the command (wiring, units, tau_applied, or a robot far from the "
                 "controller's model), or gains outside the checked conditions")
    return f"the loop has diverged at t = {t:.4g} s: {what} = {value:.4g} beyond {limit:.4g}; likely cause: {cause}"
