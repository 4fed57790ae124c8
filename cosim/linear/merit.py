"""Figures of merit of the linear models: poles, margins, sensitivity peaks, disk margins, bandwidth, step responses, step-size limits and gain sweeps."""

import math

import control as ct
import numpy as np
from scipy import optimize

from wmr_ismc.controller.step_bound import largest_sample_period

from .channel import channel_closed_loop, channel_loop_gain
from .loop import CHANNEL_INPUTS, CHANNEL_OUTPUTS, FLOOR_MS, FLOOR_PM_DEG, built_once
from .two_wheel import mimo_closed_loop, velocity_loop


def closed_loop_poles(lm, dt=0):
    """Eigenvalues of the MIMO closed loop (continuous s or discrete z)."""
    return np.sort_complex(np.linalg.eigvals(mimo_closed_loop(lm, dt).A))


def analytic_poles(lm, j):
    """Closed-loop poles of channel j derived in docs: -c, roots of p^2 + K p + L (or -K), -K_eps.

    Valid for the nominal friction-free plant (g = 1, f = fn = 0).
    """
    c, K = lm.c[j], lm.k_lin[j]
    poles = [-c]
    poles += list(np.roots([1.0, K, lm.gain[j]])) if lm.use_observer else [-K]
    if lm.use_aux:
        poles.append(-lm.k_eps)
    return np.sort_complex(np.array(poles, dtype=complex))


def frequency_grid(dt=0, h=None, n=1500):
    """Log frequency grid in rad/s: 1e-2 to 1e4, or up to 0.999 x Nyquist for discrete loops."""
    top = math.log10(0.999 * math.pi / h) if dt else 4.0
    return np.logspace(-2.0, top, n)


def response(sys, x):
    """Frequency response of a state-space system at the complex points x (s, or z if discrete), all at once:
    an array (outputs, inputs, len(x)). The value of ``sys(x)``, one batched solve instead of one per point."""
    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    x = np.atleast_1d(np.asarray(x, dtype=complex))
    if A.shape[0] == 0:
        return np.repeat(D[:, :, np.newaxis], len(x), axis=2).astype(complex)
    X = np.linalg.solve(x[:, np.newaxis, np.newaxis] * np.eye(A.shape[0]) - A, B)
    return np.moveaxis(C @ X + D, 0, -1)


def freqresp(sys, omega):
    """Frequency response of a SISO loop at the frequencies omega (rad/s), as a 1-D complex array."""
    return response(sys, np.exp(1j * omega * sys.dt) if sys.dt else 1j * omega)[0, 0]


def _refine_max(fun, omega, values):
    """Maximum of fun over a log grid, refined around the best grid point."""
    i = int(np.argmax(values))
    lo, hi = omega[max(i - 1, 0)], omega[min(i + 1, len(omega) - 1)]
    if hi <= lo:
        return float(values[i]), float(omega[i])
    res = optimize.minimize_scalar(lambda lw: -fun(10.0 ** lw), bounds=(math.log10(lo), math.log10(hi)),
                                   method="bounded", options={"xatol": 1e-10})
    if -res.fun > values[i]:
        return float(-res.fun), float(10.0 ** res.x)
    return float(values[i]), float(omega[i])


def direct_margins(L, omega=None):
    """Gain and phase margins of a SISO loop by root finding on its frequency response.

    Every sign change on the grid of |L| - 1 (gain crossover) and of Im L with Re L < 0
    (phase crossover) is refined with brentq on log frequency. Works the same for continuous
    and discrete loops (python-control's stability_margins falls back to an interpolation for
    discrete loops that missed the crossovers here).

    Returns
    -------
    dict
        gm_upper, w_gm_upper, gm_lower, w_gm_lower, pm_deg (smallest over crossovers), w_gc.
    """
    dt = L.dt
    omega = frequency_grid(dt, L.dt if dt else None) if omega is None else omega
    resp = lambda lw: freqresp(L, np.array([10.0 ** lw]))[0]  # noqa: E731
    Lw = freqresp(L, omega)
    lw = np.log10(omega)
    gc, pc = [], []
    mag = np.abs(Lw) - 1.0
    for i in np.flatnonzero(np.sign(mag[:-1]) != np.sign(mag[1:])):
        gc.append(10.0 ** optimize.brentq(lambda x: abs(resp(x)) - 1.0, lw[i], lw[i + 1], xtol=1e-14))
    im = Lw.imag
    for i in np.flatnonzero(np.sign(im[:-1]) != np.sign(im[1:])):
        if Lw.real[i] < 0.0 or Lw.real[i + 1] < 0.0:
            x = optimize.brentq(lambda x: resp(x).imag, lw[i], lw[i + 1], xtol=1e-14)
            if resp(x).real < 0.0:
                pc.append(10.0 ** x)
    pms = [(float(np.degrees(np.angle(-freqresp(L, np.array([w]))[0]))), w) for w in gc]
    gms = [(1.0 / abs(freqresp(L, np.array([w]))[0]), w) for w in pc]
    up = [g for g in gms if g[0] > 1.0]
    down = [g for g in gms if g[0] < 1.0]
    gm_up, w_up = min(up) if up else (math.inf, math.nan)
    gm_dn, w_dn = max(down) if down else (0.0, math.nan)
    pm, wgc = min(pms) if pms else (math.inf, math.nan)
    return {"gm_upper": float(gm_up), "w_gm_upper": float(w_up), "gm_lower": float(gm_dn), "w_gm_lower": float(w_dn),
            "pm_deg": float(pm), "w_gc": float(wgc)}


def library_margins(L):
    """Gain and phase margins from ct.stability_margins (continuous loops), in the form of direct_margins."""
    gms, pms, _, wpcs, wgcs, _ = ct.stability_margins(L, returnall=True)
    gms, pms, wpcs, wgcs = map(np.atleast_1d, (gms, pms, wpcs, wgcs))
    up = [(g, w) for g, w in zip(gms, wpcs) if g > 1.0 and np.isfinite(g)]
    down = [(g, w) for g, w in zip(gms, wpcs) if g < 1.0]
    gm_up, w_up = min(up) if up else (math.inf, math.nan)
    gm_dn, w_dn = max(down) if down else (0.0, math.nan)
    if len(pms):
        k = int(np.argmin(pms))
        pm, wgc = float(pms[k]), float(wgcs[k])
    else:
        pm, wgc = math.inf, math.nan
    return {"gm_upper": float(gm_up), "w_gm_upper": float(w_up), "gm_lower": float(gm_dn), "w_gm_lower": float(w_dn),
            "pm_deg": pm, "w_gc": wgc}


def siso_merits(L, omega=None):
    """Margins, crossover, Ms, Mt, disk margins and bandwidth of a SISO loop gain L.

    Returns
    -------
    dict
        gm_upper (gain increase to instability, >1, inf if none), w_gm_upper, gm_lower (gain
        decrease factor to instability, <1, 0 if none), w_gm_lower, pm_deg, w_gc, ms, w_ms,
        mt, disk_margin, disk_gm, disk_pm_deg, bandwidth (-3 dB of T = L/(1+L)), stable (bool).
    """
    dt = L.dt
    omega = frequency_grid(dt, L.dt if dt else None) if omega is None else omega
    if dt:
        out = direct_margins(L, omega)
    else:
        out = library_margins(L)
    def s_mag(w):  # noqa: E306
        lw = freqresp(L, np.array([w]))[0]
        return abs(1.0 / (1.0 + lw))
    def t_mag(w):  # noqa: E306
        lw = freqresp(L, np.array([w]))[0]
        return abs(lw / (1.0 + lw))
    Lw = freqresp(L, omega)
    ms, w_ms = _refine_max(s_mag, omega, np.abs(1.0 / (1.0 + Lw)))
    mt, _ = _refine_max(t_mag, omega, np.abs(Lw / (1.0 + Lw)))
    disk = disk_margins(1.0 / np.abs(1.0 / (1.0 + Lw) - 0.5).max())
    T = ct.feedback(L, 1)
    stable = bool(np.all(np.abs(T.poles()) < 1.0) if dt else np.all(T.poles().real < 0.0))
    bw = _bandwidth(T, omega)
    out.update({"ms": ms, "w_ms": w_ms, "mt": mt, **disk, "bandwidth": bw, "stable": stable})
    return out


def disk_margins(alpha):
    """disk_margin, disk_gm (dB), disk_pm_deg of the balanced disk (skew 0) of radius alpha = 1 / max |S - 1/2|
    (SISO; the unstructured bound with sigma_max for MIMO): the worst case over the grid, as
    control.disk_margins computes it (gain factors (2 -+ alpha) / (2 +- alpha), phase 2 atan(alpha / 2))."""
    dgm = 20.0 * math.log10((2.0 + alpha) / (2.0 - alpha)) if alpha < 2.0 else math.inf
    return {"disk_margin": float(alpha), "disk_gm": float(dgm), "disk_pm_deg": float(np.degrees(2 * math.atan(alpha / 2)))}


def _bandwidth(T, omega):
    """First frequency where |T| falls 3 dB below its DC gain, refined by root finding."""
    dc = abs(complex(T.dcgain()))
    target = dc / math.sqrt(2.0)
    mag = np.abs(freqresp(T, omega))
    below = np.flatnonzero(mag < target)
    if below.size == 0 or below[0] == 0:
        return math.nan
    i = below[0]
    f = lambda lw: abs(freqresp(T, np.array([10.0 ** lw]))[0]) - target  # noqa: E731
    return float(10.0 ** optimize.brentq(f, math.log10(omega[i - 1]), math.log10(omega[i]), xtol=1e-12))


def mimo_merits(L, omega=None):
    """MIMO figures at the plant input (both wheels cut at once).

    ct.disk_margins needs slycot for MIMO loops, which is not a dependency; the disk margin
    here is the unstructured bound alpha = 1 / max_w sigma_max(S - I/2) (balanced disk,
    skew 0). It is a lower bound of the margin for independent perturbations of each wheel,
    and exact when the loop is a scalar times the identity.
    """
    dt = L.dt
    omega = frequency_grid(dt, L.dt if dt else None) if omega is None else omega
    resp = np.moveaxis(response(L, np.exp(1j * omega * dt) if dt else 1j * omega), -1, 0)  # (n, 2, 2)
    I2 = np.eye(2)
    S = np.linalg.inv(I2 + resp)
    s_max, t_max, b_max = (np.linalg.svd(X, compute_uv=False)[:, 0] for X in (S, I2 - S, S - 0.5 * I2))
    k = int(np.argmax(s_max))
    return {**disk_margins(1.0 / b_max.max()), "ms_sigma": float(s_max[k]), "w_ms": float(omega[k]),
            "mt_sigma": float(t_max.max())}


def step_metrics(lm, j, dt=0, t_final=2.0):
    """step_info of channel j: reference step r -> nu (feedforward rdot = 0), and a
    disturbance step dist -> q_c (the law learning the disturbance), with the peak velocity error."""
    cl = channel_closed_loop(lm, j, dt=dt)
    n = int(round(t_final / lm.h)) + 1
    t = np.linspace(0.0, (n - 1) * lm.h, n) if dt else np.linspace(0.0, t_final, 4001)
    ref = ct.step_response(cl, T=t, input=CHANNEL_INPUTS.index("r"))
    dist = ct.step_response(cl, T=t, input=CHANNEL_INPUTS.index("dist"))
    nu_ref = np.squeeze(ref.outputs[CHANNEL_OUTPUTS.index("nu")])
    qc_dist = np.squeeze(dist.outputs[CHANNEL_OUTPUTS.index("q_c")])
    e_dist = np.squeeze(dist.outputs[CHANNEL_OUTPUTS.index("e")])
    info_ref = ct.step_info(nu_ref, T=t, yfinal=1.0)
    info_dist = ct.step_info(qc_dist, T=t, yfinal=1.0)
    keys = ("RiseTime", "SettlingTime", "Overshoot", "Peak", "PeakTime")
    out = {f"ref_{k}": float(info_ref[k]) for k in keys}
    out.update({f"dist_{k}": float(info_dist[k]) for k in keys})
    i = int(np.argmax(np.abs(e_dist)))
    out["dist_peak_error"] = float(abs(e_dist[i]))
    out["dist_peak_error_time"] = float(t[i])
    return out


def stable_step(loop, h_lo, h_hi, n=60, xtol=1e-12):
    """Largest sample time at which a :class:`cosim.linear.sampled.SampledLoop` is stable (spectral radius
    < 1): the bracket scanned on a log grid of n points (the radius need not be monotone in h), then bisected."""
    hs = np.logspace(math.log10(h_lo), math.log10(h_hi), n)
    rho = np.array([loop.spectral_radius(h) for h in hs])
    if rho[0] >= 1.0:
        raise ValueError(f"the discrete {loop.continuous.name.replace('_', ' ')} is unstable already at h = {h_lo} s")
    bad = np.flatnonzero(rho >= 1.0)
    if bad.size == 0:
        return math.inf
    i = bad[0]
    return float(optimize.brentq(lambda h: loop.spectral_radius(h) - 1.0, hs[i - 1], hs[i], xtol=xtol))


@built_once
def largest_stable_step(lm, h_lo=1e-5, h_hi=1.0):
    """Largest sample time at which the discrete velocity loop is stable (spectral radius < 1): :func:`stable_step`."""
    return stable_step(velocity_loop(lm), h_lo, h_hi)


def torque_limit_step(lm):
    """(h, condition): the largest sample period under the torque limit, the controller's own
    (wmr_ismc.controller.step_bound, the number the FMU reports as step.max), for the loop's parameters."""
    return largest_sample_period(lm.controller_params)


def floor_merits(lm, h, aux_path=True, n=400, loop=None):
    """(worst PM over channels in degrees, worst Ms, stable) of the discrete loops at sample time h (coarse grid).

    ``loop`` is the velocity loop of lm (:func:`cosim.linear.two_wheel.velocity_loop`), built when not given.
    """
    m = lm.replace(h=h)
    pm, ms = math.inf, 0.0
    for j in range(2):
        L = channel_loop_gain(m, j, dt=True, aux_path=aux_path)
        omega = frequency_grid(True, h, n)
        pm = min(pm, direct_margins(L, omega)["pm_deg"])
        ms = max(ms, float(np.abs(1.0 / (1.0 + freqresp(L, omega))).max()))
    return pm, ms, (loop or velocity_loop(lm)).spectral_radius(h) < 1.0


def largest_step_meeting_floors(lm, h_stable, aux_path=True, pm_floor=FLOOR_PM_DEG, ms_floor=FLOOR_MS):
    """Largest h below h_stable at which both channels keep PM >= pm_floor and Ms <= ms_floor.

    Scans 30 steps up to h_stable and bisects the first violation (margins decay with h here).
    """
    loop = velocity_loop(lm)

    def ok(h):
        pm, ms, stable = floor_merits(lm, h, aux_path, loop=loop)
        return stable and pm >= pm_floor and ms <= ms_floor
    hs = np.linspace(h_stable / 30.0, h_stable * 0.999, 30)
    if not ok(hs[0]):
        hs = np.concatenate([[hs[0] / 100.0, hs[0] / 10.0], hs])
        if not ok(hs[0]):
            return 0.0
    for a, b in zip(hs[:-1], hs[1:]):
        if not ok(b):
            for _ in range(30):
                mid = 0.5 * (a + b)
                a, b = (mid, b) if ok(mid) else (a, mid)
            return float(a)
    return float(hs[-1])


SWEEPS = {"c": ("c", True), "lambda2": ("lambda2", False), "k_tanh": ("k_tanh", False), "observer_gain": ("gain", True)}


def gain_sweep(lm, parameter, factors, aux_path=True):
    """Poles and continuous margins of channel v as one gain is scaled by each factor.

    Parameters
    ----------
    parameter : {'c', 'lambda2', 'k_tanh', 'observer_gain'}
    factors : sequence of float
        Multipliers of the scenario's value.
    """
    if parameter not in SWEEPS:
        raise ValueError(f"unknown sweep parameter {parameter!r}; choose one of {', '.join(SWEEPS)}")
    field, per_channel = SWEEPS[parameter]
    base = getattr(lm, field)
    rows = []
    for f in factors:
        value = tuple(f * b for b in base) if per_channel else f * base
        m = lm.replace(**{field: value})
        poles = np.linalg.eigvals(channel_closed_loop(m, 0).A)
        merits = siso_merits(channel_loop_gain(m, 0, aux_path=aux_path))
        rows.append({"factor": float(f), "value": float(value[0] if per_channel else value),
                     "poles": [[float(p.real), float(p.imag)] for p in np.sort_complex(poles)],
                     "pm_deg": merits["pm_deg"], "gm_upper": merits["gm_upper"], "gm_lower": merits["gm_lower"],
                     "ms": merits["ms"], "bandwidth": merits["bandwidth"],
                     "h_stable": largest_stable_step(m)})
    return rows
