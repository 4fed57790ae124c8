"""The real loop of one velocity channel, sampled: the speeds measured late, noisy and from encoders, the torque
applied through a lag, and the damped law's speed estimate between the two (docs/linear-analysis.md, "The real
loop").

One sample of the loop, from the state after sample k to the state after sample k + 1, in the order the
co-simulation meets it (plant, then controller; per channel j, in nominal acceleration units q = Mbar_n^-1 tau)::

    q_c = -(c + K - fn) nu_u - K c z + dhat + K_s eps            the command of sample k (r = r' = 0: perturbations)
    qa' = (q_c + inj - qa) / T_a,  nu' = g qa - f nu,  I' = nu    plant over [t_k, t_k+1], exact (zero-order hold);
                                                                  qa = q_c + inj without a lag, I(t_k) = 0
    m = I / h (encoders: counts differenced over the step) or nu  the speed measured at t_k+1, in its units:
    y = sigma m + n                                               sigma the encoders' scale, n the noise
    read = y delayed by delay.steps samples (a shift register)
    c_in = kappa read                                             kappa = 1 / sigma calibrated (damped law), else 1
    tracker (damped law, speed_estimate.bandwidth > 0), a = q_c - fn nu_u - dhat the model's acceleration:
        rho = e + h c_in - h nu_u - h^2/2 (a + b)
        nu_u+ = nu_u + h (a + b) + beta/h rho,  b+ = b + gamma/h^2 rho,  e+ = (1 - alpha) rho
    else nu_u+ = c_in
    z+ = z + h nu_u,  dhat+ = dhat - h L (nu_u + c z),  eps+ = e^(-K_eps h) eps (+ its input, as wired)

Each quantity is a row of coefficients over (state, inputs), so that the lines above are the code and the
next state's rows are the matrices (:class:`_Rows`). The calibration is a factor at the operating point, its
slow dynamics left out; saturation, Coulomb friction's stop and the encoders' quantisation are not linear (the
last is counted as noise: :func:`quantisation_noise`).
"""

import dataclasses
import math

import control as ct
import numpy as np
from scipy import linalg, optimize

from wmr_ismc.controller.speed_estimate import tracker_gains
from wmr_ismc.plant.sensors import Sensors

from .channel import channel_coefficients
from .loop import CHANNELS, built_once
from .merit import frequency_grid, freqresp, siso_merits
from .sampled import zoh

INPUTS = ("noise", "inj")  # noise on the measured speed (its units), torque injected at the plant input (q units)
OUTPUTS = ("q_c", "tau", "nu")  # command (q units), its wheel torque (N.m), the true speed
JITTER_SHARE = 0.1  # the torque jitter whose noise level the analysis reports, as a share of tau_max
LARGEST_DELAY = 200  # samples of extra delay searched for the delay margin
LAG_RANGE = (1e-5, 10.0)  # s: the actuator lags searched for the largest stable one


@dataclasses.dataclass(frozen=True, eq=False)
class RealChannel:
    """What the real loop of channel j adds to the velocity loop of :class:`cosim.linear.loop.LoopModel`."""

    delay_steps: int  # delay.steps, plus an extra delay of a scan
    lag: float  # actuator.time_constant (s)
    encoders: bool  # speeds from counts differenced over the step (sensor.counts_per_rev > 0)
    scale: float  # measured over true speed of the encoders' geometry (sigma)
    kappa: float  # the calibration's factor at the operating point
    tracker: tuple  # (alpha, beta, gamma) of the speed estimate, () without one
    wheel_torque: float  # N.m of each wheel's torque per unit q of this channel (|Mbar_n[0, j]|)


def real_channel(lm, j, extra_delay=0, lag=None):
    """The :class:`RealChannel` of channel j of ``lm`` from its scenario's plant and controller parameters;
    ``extra_delay`` samples more of measurement delay, ``lag`` another actuator time constant (the scans)."""
    p, q = lm.controller_params, lm.plant_params
    scale = (Sensors(q).speed_v, Sensors(q).speed_w)[j]
    damped = p["law"] == "damped"
    bandwidth = p["speed_estimate.bandwidth"] if damped else 0.0
    return RealChannel(delay_steps=q["delay.steps"] + extra_delay,
                       lag=q["actuator.time_constant"] if lag is None else lag,
                       encoders=q["sensor.counts_per_rev"] > 0, scale=scale,
                       kappa=1.0 / scale if damped and p["speed_estimate.calibration_time"] else 1.0,
                       tracker=tracker_gains(bandwidth, lm.h) if bandwidth else (),
                       wheel_torque=float(abs(lm.m_nominal[0, j])))


class _Rows:
    """Linear expressions over named states and inputs, as rows of coefficients: ``rows[name]`` the expression of
    a state or input, arithmetic by numpy."""

    def __init__(self, states, inputs):
        self.states, self.inputs = list(states), list(inputs)
        n = len(self.states) + len(self.inputs)
        self._unit = {name: row for name, row in zip(self.states + self.inputs, np.eye(n))}

    def __getitem__(self, name):
        return self._unit[name]

    def split(self, rows):
        """(A, B) of the stacked rows of the next state."""
        m = np.array(rows).reshape(len(rows), -1)
        return m[:, :len(self.states)], m[:, len(self.states):]


def _states(lm, rc):
    plant = (["qa"] if rc.lag else []) + ["nu"]
    register = [f"y{i}" for i in range(rc.delay_steps)]
    controller = (["nu_u"] + (["e", "b"] if rc.tracker else []) + ["z"] + (["dhat"] if lm.use_observer else [])
                  + (["eps"] if lm.use_aux else []))
    return plant + register + controller


def _one_sample(lm, j, rc, opened):
    """(states, A, B, C, D) of one sample of the real loop of channel j (docstring of the module); ``opened``: the
    loop cut at the plant input, whose torque is then the input ``q`` in place of the command plus ``inj``."""
    g, f, fn = channel_coefficients(lm, j)
    c, K, h = lm.c[j], lm.k_lin[j], lm.h
    states = _states(lm, rc)
    x = _Rows(states, ("noise", "q") if opened else INPUTS)
    zero = 0.0 * x["nu"]
    dhat = x["dhat"] if lm.use_observer else zero
    eps = x["eps"] if lm.use_aux else zero
    q_c = -(c + K - fn) * x["nu_u"] - K * c * x["z"] + dhat + (lm.k_s * eps if lm.use_aux else zero)
    u = x["q"] if opened else q_c + x["inj"]
    # the plant over the step: states (qa, nu, I) from I = 0, the input u held
    a_c = np.array([[-1.0 / rc.lag, 0.0, 0.0], [g, -f, 0.0], [0.0, 1.0, 0.0]]) if rc.lag else None
    if rc.lag:
        phi, gam = zoh(a_c, np.array([[1.0 / rc.lag], [0.0], [0.0]]), h)
        start = (x["qa"], x["nu"], zero)
    else:
        phi, gam = zoh(np.array([[-f, 0.0], [1.0, 0.0]]), np.array([[g], [0.0]]), h)
        start = (x["nu"], zero)
    after = [sum(phi[i, k] * start[k] for k in range(len(start))) + gam[i, 0] * u for i in range(len(start))]
    nu_next, integral = after[-2], after[-1]
    measured = rc.scale * (integral / h if rc.encoders else nu_next) + x["noise"]
    register = [x[f"y{i}"] for i in range(rc.delay_steps)]
    read = register[-1] if register else measured
    c_in = rc.kappa * read
    nxt = {"nu": nu_next, **({"qa": after[0]} if rc.lag else {})}
    nxt.update({f"y{i}": r for i, r in enumerate([measured] + register[:-1])})
    if rc.tracker:
        alpha, beta, gamma = rc.tracker
        driven = q_c - fn * x["nu_u"] - dhat + x["b"]
        rho = x["e"] + h * c_in - h * x["nu_u"] - 0.5 * h * h * driven
        nxt.update(nu_u=x["nu_u"] + h * driven + beta / h * rho, b=x["b"] + gamma / (h * h) * rho,
                   e=(1.0 - alpha) * rho)
    else:
        nxt["nu_u"] = c_in
    nxt["z"] = x["z"] + h * x["nu_u"]
    if lm.use_observer:
        nxt["dhat"] = dhat - h * lm.gain[j] * (x["nu_u"] + c * x["z"])
    if lm.use_aux:
        decay = math.exp(-lm.k_eps * h)
        seen = (u - q_c) if lm.aux_sees_applied else zero  # what the applied torque input adds to the command
        nxt["eps"] = decay * eps + (1.0 - decay) / lm.k_eps * seen
    A, B = x.split([nxt[s] for s in states])
    C, D = x.split([q_c, rc.wheel_torque * q_c, x["nu"]])
    return states, A, B, C, D


@built_once
def real_closed_loop(lm, j, extra_delay=0, lag=None):
    """The discrete real loop of channel j: inputs noise, inj; outputs q_c, tau (one wheel's torque), nu."""
    states, A, B, C, D = _one_sample(lm, j, real_channel(lm, j, extra_delay, lag), opened=False)
    return ct.ss(A, B, C, D, dt=lm.h, inputs=list(INPUTS), outputs=list(OUTPUTS), states=states,
                 name=f"real_{CHANNELS[j]}")


@built_once
def real_loop_gain(lm, j):
    """The discrete loop gain of the real loop of channel j cut at the plant input: L = -(q -> q_c)."""
    states, A, B, C, D = _one_sample(lm, j, real_channel(lm, j), opened=True)
    return ct.ss(A, B[:, 1:], -C[:1], -D[:1, 1:], dt=lm.h, inputs=["q"], outputs=["-q_c"], states=states,
                 name=f"L_real_{CHANNELS[j]}")


def spectral_radius(sys):
    return float(np.abs(np.linalg.eigvals(np.asarray(sys.A))).max())


def delay_margin_s(L):
    """The smallest pure delay (s) that makes the loop L e^{-j w tau} pass through -1, over every gain crossover of
    the discrete loop gain L (inf without one): ((angle L + pi) mod 2 pi) / w at each crossover."""
    omega = frequency_grid(True, L.dt, 4000)
    mag = np.abs(freqresp(L, omega)) - 1.0
    lw = np.log10(omega)
    margins = []
    for i in np.flatnonzero(np.sign(mag[:-1]) != np.sign(mag[1:])):
        x = optimize.brentq(lambda v: abs(freqresp(L, np.array([10.0 ** v]))[0]) - 1.0, lw[i], lw[i + 1], xtol=1e-14)
        w = 10.0 ** x
        margins.append(((np.angle(freqresp(L, np.array([w]))[0]) + math.pi) % (2.0 * math.pi)) / w)
    return float(min(margins)) if margins else math.inf


def delay_margin_samples(lm, j):
    """The most samples of extra measurement delay with which the real loop of channel j stays stable (-1: it is
    unstable already), searched up to :data:`LARGEST_DELAY`."""
    for extra in range(LARGEST_DELAY + 1):
        if spectral_radius(real_closed_loop(lm, j, extra)) >= 1.0:
            return extra - 1
    return LARGEST_DELAY


def largest_stable_lag(lm, j):
    """The largest actuator time constant (s) with which the real loop of channel j is stable: a log scan of
    :data:`LAG_RANGE`, then bisection (inf where all of it is stable, 0 where the loop is unstable without one)."""
    radius = lambda lag: spectral_radius(real_closed_loop(lm, j, 0, lag)) - 1.0  # noqa: E731
    if spectral_radius(real_closed_loop(lm, j, 0, 0.0)) >= 1.0:
        return 0.0
    lags = np.logspace(*np.log10(LAG_RANGE), 40)
    values = [radius(lag) for lag in lags]
    if values[0] >= 0.0:
        return 0.0
    bad = [i for i, v in enumerate(values) if v >= 0.0]
    if not bad:
        return math.inf
    i = bad[0]
    return float(optimize.brentq(radius, lags[i - 1], lags[i], xtol=1e-9))


def noise_gains(sys, output="tau"):
    """(RMS gain, jitter gain) from white per-sample noise to ``output`` of the stable discrete loop ``sys``: the
    output's RMS per unit noise RMS (the discrete H2 norm, sqrt(C P C' + D D'), P = A P A' + B B'), and the RMS of
    its sample-to-sample difference per unit noise RMS, sqrt(2 (R0 - R1)) with R0 = C P C' + D D' and
    R1 = C A P C' + C B D' (the output's lag-one autocovariance)."""
    A = np.asarray(sys.A)
    b = np.asarray(sys.B)[:, [sys.input_labels.index("noise")]]
    k = sys.output_labels.index(output)
    c, d = np.asarray(sys.C)[[k]], np.asarray(sys.D)[[k]][:, [sys.input_labels.index("noise")]]
    P = linalg.solve_discrete_lyapunov(A, b @ b.T)
    r0 = float((c @ P @ c.T + d @ d.T)[0, 0])
    r1 = float((c @ A @ P @ c.T + c @ b @ d.T)[0, 0])
    return math.sqrt(r0), math.sqrt(max(0.0, 2.0 * (r0 - r1)))


def quantisation_noise(lm, j):
    """The RMS of the white source xi of channel j's measured-speed error from encoder counts, 0 without encoders.

    Each wheel's count error eps is uniform over one count q (variance q^2/12) and taken independent from step to
    step; the speeds differenced over a step carry (eps_k - eps_k-1) / h, channel j the two wheels' times
    r_a/2 (v) or r_a/(2 b_a) (w): the error is xi_k - xi_k-1 with xi of RMS geometry sqrt(2/12) q / h, whose
    torque has the RMS of the jitter of a white noise xi (:func:`noise_gains`)."""
    q = lm.plant_params
    counts = q["sensor.counts_per_rev"]
    if not counts:
        return 0.0
    geometry = 0.5 * q["sensor.wheel_radius"] / (1.0 if j == 0 else q["sensor.half_track"])
    return geometry * math.sqrt(2.0 / 12.0) * (2.0 * math.pi / counts) / lm.h


def real_merits(lm):
    """Every figure of the real loop of ``lm``, per channel: stability, margins, delay margin, noise gains."""
    out = {"parameters": {}}
    for j, ch in enumerate(CHANNELS):
        rc = real_channel(lm, j)
        cl = real_closed_loop(lm, j)
        radius = spectral_radius(cl)
        entry = {"spectral_radius": radius, "stable": radius < 1.0}
        out["parameters"][ch] = {"delay_steps": rc.delay_steps, "actuator_time_constant_s": rc.lag,
                                 "encoders": rc.encoders, "sensor_scale": rc.scale, "calibration": rc.kappa,
                                 "estimator": bool(rc.tracker), "wheel_torque_per_q": rc.wheel_torque}
        if radius < 1.0:
            L = real_loop_gain(lm, j)
            merits = siso_merits(L)
            entry.update({k: merits[k] for k in ("pm_deg", "w_gc", "gm_upper", "gm_lower", "ms", "mt", "disk_margin",
                                                 "disk_gm", "disk_pm_deg")})
            tau = delay_margin_s(L)
            rms, jitter = noise_gains(cl)
            sigma_q = quantisation_noise(lm, j)
            entry.update({"delay_margin_s": tau, "delay_margin_samples": tau / lm.h,
                          "delay_margin_whole_samples": delay_margin_samples(lm, j),
                          "largest_stable_lag_s": largest_stable_lag(lm, j),
                          "torque_rms_per_noise": rms, "torque_jitter_per_noise": jitter,
                          "noise_for_jitter": JITTER_SHARE * lm.tau_max / jitter if jitter else math.inf,
                          "quantisation_noise": sigma_q, "quantisation_torque_rms": jitter * sigma_q})
        out[ch] = entry
    out["jitter_share"] = JITTER_SHARE
    return out
