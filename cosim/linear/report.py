"""The linear-analysis report: ``analyze()`` writes report.md, linear.json and PNG figures.

Every number in report.md is formatted by :func:`fmt` from the dict that is written to
linear.json, so the two agree by construction (tests/test_linear.py checks it).
"""

import json
import logging
import math
from pathlib import Path

import numpy as np

from . import linear

log = logging.getLogger(__name__)

SWEEP_FACTORS = (0.25, 0.5, 1.0, 2.0, 4.0)
QUICK_SWEEP_FACTORS = (0.5, 1.0, 2.0)
CHECK_FREQUENCIES = (2.0, 5.0, 10.0, 20.0, 40.0)  # rad/s, below and around the bandwidth
QUICK_CHECK_FREQUENCIES = (2.0, 20.0)
STEP_FACTORS = (0.9, 0.97, 1.03, 1.1)  # of the predicted largest stable step, co-simulated
QUICK_STEP_FACTORS = (0.9, 1.1)
BACKENDS = ("fmu", "inprocess")
LOOPS = ("as_wired", "actuator")  # aux_path True / False in cosim.linear
BANDWIDTH_DB = -3


def fmt(x):
    """The one number format of the report (4 significant digits)."""
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if x is None or not math.isfinite(x):
        return "inf" if x == math.inf else ("-inf" if x == -math.inf else "n/a")
    return f"{x:.4g}"


def _pole_pairs(poles):
    """Poles as [re, im] pairs (JSON has no complex numbers)."""
    return [[float(p.real), float(p.imag)] for p in np.sort_complex(np.asarray(poles, dtype=complex))]


def _fmt_pole(p):
    re, im = p
    return fmt(re) if im == 0.0 else f"{fmt(re)} {'+' if im > 0 else '-'} {fmt(abs(im))} j"


def _rel_diff(a, b):
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def _agreement(lm):
    """Largest relative differences between the three constructions of the same loop."""
    omega = np.logspace(-1, 3, 9)
    cont = linear.mimo_closed_loop(lm)
    lin = linear.linearized_loop(lm)
    out = {"interconnect_vs_linearize": _rel_diff(lin(1j * omega), cont(1j * omega))}
    z = np.exp(1j * omega * lm.h)
    disc = linear.mimo_closed_loop(lm, dt=True)
    worst_c, worst_d = 0.0, 0.0
    # loop input/output indices of channel j in the MIMO closed loop: r_j -> nu_j
    for j in range(2):
        hand = linear.channel_closed_loop(lm, j)
        hand_d = linear.channel_closed_loop(lm, j, dt=True)
        worst_c = max(worst_c, _rel_diff(np.squeeze(hand(1j * omega)[0, 0]), np.squeeze(cont(1j * omega)[j, j])))
        worst_d = max(worst_d, _rel_diff(np.squeeze(hand_d(z)[0, 0]), np.squeeze(disc(z)[j, j])))
    out["handbuilt_vs_interconnect"] = worst_c
    out["handbuilt_vs_interconnect_discrete"] = worst_d
    return out


def _euler_step_limit(poles):
    """Largest h with |1 + h p| < 1 for every continuous pole p: the forward-Euler stability limit."""
    lim = [-2.0 * p.real / abs(p) ** 2 for p in poles if p.real < 0.0]
    return float(min(lim))


def resolve_backend(backend, fmu_dir="build/fmus"):
    """The simulation backend of the nonlinear checks.

    Parameters
    ----------
    backend : {'fmu', 'inprocess'} or callable
        'fmu': co-simulate WMRController.fmu and WMRPlant.fmu (built into ``fmu_dir`` when missing
        or stale); 'inprocess': the library loop; a callable is used as it is.
    """
    if callable(backend):
        return backend
    if backend == "inprocess":
        return linear.inprocess_backend
    if backend == "fmu":
        from .run_command import ensure_fmus
        return linear.fmu_backend(ensure_fmus(fmu_dir))
    raise ValueError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)} or pass a function")


def _whole_loop(lm):
    """Poles, largest stable step and loop gains of the whole loop (kinematic law closed)."""
    poles = np.linalg.eigvals(linear.full_closed_loop(lm).A)
    disc = np.linalg.eigvals(linear.full_closed_loop(lm, dt=True).A)
    loops = {}
    for name, aux_path in zip(LOOPS, (True, False)):
        loops[name] = {}
        for j, ch in enumerate(linear.CHANNELS):
            loops[name][ch] = linear.siso_merits(linear.full_loop_gain(lm, j, aux_path=aux_path))
            loops[name][f"{ch}_discrete"] = linear.siso_merits(linear.full_loop_gain(lm, j, dt=True, aux_path=aux_path))
    return {"poles": _pole_pairs(poles), "discrete_spectral_radius": float(np.abs(disc).max()),
            "h_stable": linear.full_largest_stable_step(lm), "loops": loops}


def compute(scenario="paper-circle", quick=False, backend="fmu"):
    """Every figure of merit of the velocity loop of ``scenario``, as a JSON-ready dict.

    Parameters
    ----------
    scenario : str or cosim.scenario.Scenario
    quick : bool
        Fewer sweep points and nonlinear checks (for tests).
    backend : {'fmu', 'inprocess'} or callable
        Simulation backend for the nonlinear checks (see :func:`resolve_backend`).
    """
    backend = resolve_backend(backend)
    lm = linear.loop_model(scenario)
    h = lm.h
    d = {"scenario": lm.scenario, "sample_time_s": h, "backend": getattr(backend, "__name__", str(backend)),
         "floors": {"pm_deg": linear.FLOOR_PM_DEG, "ms": linear.FLOOR_MS}, "bandwidth_db": BANDWIDTH_DB,
         "operating_point": {"v": lm.nu_op[0], "w": lm.nu_op[1], "tau_right": lm.tau_op[0], "tau_left": lm.tau_op[1],
                             "s_v": lm.s_op[0], "s_w": lm.s_op[1], "K_v": lm.k_lin[0], "K_w": lm.k_lin[1],
                             "tau_max": lm.tau_max},
         "gains": {"c_v": lm.c[0], "c_w": lm.c[1], "lambda1": lm.lambda1, "lambda2": lm.lambda2, "k_tanh": lm.k_tanh,
                   "L_v": lm.gain[0], "L_w": lm.gain[1], "k_eps": lm.k_eps, "k_s": lm.k_s}}
    log.info("linear analysis of %s at h = %g s", lm.scenario, h)
    cont_poles = linear.closed_loop_poles(lm)
    disc_poles = linear.closed_loop_poles(lm, dt=True)
    d["poles"] = {"continuous": _pole_pairs(cont_poles), "discrete": _pole_pairs(disc_poles),
                  "discrete_spectral_radius": float(np.abs(disc_poles).max())}
    try:
        d["poles"]["analytic"] = {ch: _pole_pairs(linear.analytic_poles(lm, j)) for j, ch in enumerate(linear.CHANNELS)}
    except ValueError:
        pass
    d["agreement"] = _agreement(lm)
    loops = {}
    for name, aux_path in zip(LOOPS, (True, False)):
        entry = {}
        for j, ch in enumerate(linear.CHANNELS):
            entry[ch] = linear.siso_merits(linear.channel_loop_gain(lm, j, aux_path=aux_path))
            entry[f"{ch}_discrete"] = linear.siso_merits(linear.channel_loop_gain(lm, j, dt=True, aux_path=aux_path))
        for wheel in linear.WHEELS:
            entry[f"{wheel}_wheel"] = linear.siso_merits(linear.mimo_loop_gain(lm, aux_path=aux_path, broken=(wheel,)))
        entry["both"] = linear.mimo_merits(linear.mimo_loop_gain(lm, aux_path=aux_path))
        entry["both_discrete"] = linear.mimo_merits(linear.mimo_loop_gain(lm, dt=True, aux_path=aux_path))
        loops[name] = entry
    d["loops"] = loops
    whole = linear.has_whole_loop(lm)
    if whole:
        d["whole_loop"] = _whole_loop(lm)
    d["steps"] = {ch: {"continuous": linear.step_metrics(lm, j), "discrete": linear.step_metrics(lm, j, dt=True)}
                  for j, ch in enumerate(linear.CHANNELS)}
    h_stable = linear.largest_stable_step(lm)
    sizes = {"h_stable": h_stable, "h_stable_euler": _euler_step_limit(cont_poles)}
    for name, aux_path in zip(LOOPS, (True, False)):
        sizes[f"h_floor_{name}"] = linear.largest_step_meeting_floors(lm, h_stable, aux_path=aux_path)
    grid = np.concatenate([np.logspace(-4, math.log10(0.9 * h_stable), 6 if quick else 12),
                           [0.99 * h_stable, 1.05 * h_stable]])
    sweep = []
    for hh in grid:
        row = {"h": float(hh), "spectral_radius": linear.spectral_radius(lm, hh)}
        for name, aux_path in zip(LOOPS, (True, False)):
            pm, ms, _ = linear.floor_merits(lm, hh, aux_path=aux_path)
            row[f"pm_deg_{name}"], row[f"ms_{name}"] = pm, ms
        sweep.append(row)
    sizes["sweep"] = sweep
    d["step_size"] = sizes
    factors = QUICK_SWEEP_FACTORS if quick else SWEEP_FACTORS
    d["gain_sweeps"] = {p: linear.gain_sweep(lm, p, factors) for p in linear.SWEEPS}
    # nonlinear checks with the backend
    nl = {"step": {}, "frequency": {}, "stability": None}
    for ch in linear.CHANNELS:
        r = linear.step_check(scenario, channel=ch, stop_time=0.5 if quick else 1.0, backend=backend)
        nl["step"][ch] = {k: r[k] for k in ("amplitude", "saturated", "whole_loop", "max_error_ratio", "nu_error_ratio",
                                            "max_error_ratio_velocity_loop", "nu_error_ratio_velocity_loop")}
        nl["step"][ch]["series"] = {k: np.asarray(r[k]).tolist() for k in ("time", "qc_linear", "qc_nonlinear")}
    freqs = QUICK_CHECK_FREQUENCIES if quick else CHECK_FREQUENCIES
    for ch in linear.CHANNELS:
        nl["frequency"][ch] = linear.frequency_check(scenario, channel=ch, frequencies=freqs, backend=backend,
                                                     periods=2 if quick else 3)
    h_star = d["whole_loop"]["h_stable"] if whole else h_stable
    nl["stability"] = linear.stability_check(scenario, h_star=h_star, stop_time=1.5 if quick else 3.0,
                                             factors=QUICK_STEP_FACTORS if quick else STEP_FACTORS, backend=backend)
    d["nonlinear"] = nl
    return d


# ----------------------------------------------------------------------------------------
# Figures


def _figures(d, lm, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = {}
    omega = linear.frequency_grid(0)
    # Bode of L, S, T for channel v (velocity loop), and L of the whole loop per channel with the measured points
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for name, aux_path, style in (("as wired", True, "-"), ("actuator", False, "--")):
        L = linear.channel_loop_gain(lm, 0, aux_path=aux_path)
        Lw = np.squeeze(L(1j * omega))
        S = 1.0 / (1.0 + Lw)
        T = Lw * S
        for val, lab, col in ((Lw, "L", "C0"), (S, "S", "C1"), (T, "T", "C2")):
            ax_m.semilogx(omega, 20 * np.log10(np.abs(val)), style, color=col, label=f"{lab} v ({name})")
        ax_p.semilogx(omega, np.degrees(np.unwrap(np.angle(Lw))), style, color="C0", label=f"L v ({name})")
    whole = "whole_loop" in d
    for ch, rows in d["nonlinear"]["frequency"].items():
        col, marker = ("C3", "x") if ch == "v" else ("C4", "+")
        j = linear.CHANNELS.index(ch)
        Lwhole = linear.full_loop_gain(lm, j, aux_path=True) if whole else linear.channel_loop_gain(lm, j)
        resp = np.squeeze(Lwhole(1j * omega))
        label = "whole loop" if whole else "velocity loop"
        ax_m.semilogx(omega, 20 * np.log10(np.abs(resp)), ":", color=col, label=f"L {ch} ({label}, as wired)")
        ax_p.semilogx(omega, np.degrees(np.unwrap(np.angle(resp))), ":", color=col, label=f"L {ch} ({label})")
        w = [r["omega"] for r in rows]
        ax_m.semilogx(w, [r["gain_db_measured"] for r in rows], marker, color="k",
                      label=f"L {ch} measured ({d['backend']})")
        lin_phase = np.interp(np.log(w), np.log(omega), np.degrees(np.unwrap(np.angle(resp))))
        meas = np.array([r["phase_deg_measured"] for r in rows])
        # put the measured phase on the same branch as the unwrapped linear phase
        meas = meas + 360.0 * np.round((lin_phase - meas) / 360.0)
        ax_p.semilogx(w, meas, marker, color="k", label=f"L {ch} measured")
    ax_m.set_ylim(-40, 80)
    ax_m.set_ylabel("gain (dB)")
    ax_p.set_ylabel("phase of L (deg)")
    ax_p.set_xlabel("frequency (rad/s)")
    ax_m.legend(fontsize=6, ncol=2)
    ax_p.legend(fontsize=6)
    ax_m.grid(True, which="both", alpha=0.3)
    ax_p.grid(True, which="both", alpha=0.3)
    ax_m.set_title(f"loop broken at the plant input ({d['scenario']})")
    files["bode"] = _save(fig, out, "bode.png")
    # Nyquist
    fig, ax = plt.subplots(figsize=(6, 6))
    for name, aux_path, style in (("as wired", True, "-"), ("actuator", False, "--")):
        Lw = np.squeeze(linear.channel_loop_gain(lm, 0, aux_path=aux_path)(1j * np.logspace(0, 4, 3000)))
        ax.plot(Lw.real, Lw.imag, style, label=f"L ({name})")
        ax.plot(Lw.real, -Lw.imag, style, alpha=0.3)
    t = np.linspace(0, 2 * np.pi, 200)
    ms = d["floors"]["ms"]
    ax.plot(-1 + np.cos(t) / ms, np.sin(t) / ms, "k:", label="|S| = Ms floor")
    ax.plot([-1], [0], "r+", markersize=12)
    ax.set_xlim(-4, 2)
    ax.set_ylim(-3, 3)
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Nyquist of L, channel v (w >= 1 rad/s)")
    files["nyquist"] = _save(fig, out, "nyquist.png")
    # pole-zero maps
    fig, (ax_c, ax_d) = plt.subplots(1, 2, figsize=(10, 4.5))
    cl = linear.mimo_closed_loop(lm)
    p = np.array([complex(*x) for x in d["poles"]["continuous"]])
    ax_c.plot(p.real, p.imag, "kx", label="closed-loop poles")
    z = linear.channel_loop_gain(lm, 0).zeros()
    ax_c.plot(z.real, z.imag, "o", mfc="none", label="zeros of L (v)")
    ax_c.set_title("continuous")
    ax_c.grid(True, alpha=0.3)
    ax_c.legend(fontsize=8)
    pd = np.array([complex(*x) for x in d["poles"]["discrete"]])
    ax_d.plot(pd.real, pd.imag, "kx")
    t = np.linspace(0, 2 * np.pi, 400)
    ax_d.plot(np.cos(t), np.sin(t), "k:", lw=0.8)
    ax_d.set_xlim(0.9, 1.01)
    ax_d.set_ylim(-0.05, 0.05)
    ax_d.set_title(f"discrete, h = {fmt(d['sample_time_s'])} s")
    ax_d.grid(True, alpha=0.3)
    del cl
    files["pzmap"] = _save(fig, out, "pzmap.png")
    # linear vs nonlinear steps
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, (ch, r) in zip(axes, d["nonlinear"]["step"].items()):
        s = r["series"]
        a = r["amplitude"]
        ax.plot(s["time"], np.array(s["qc_linear"]) / a, label="linear (discrete, whole loop)")
        ax.plot(s["time"], np.array(s["qc_nonlinear"]) / a, "--", label=f"nonlinear ({d['backend']})")
        ax.set_title(f"channel {ch}: command response to a torque step at the plant input")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("q_c / step")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    files["steps"] = _save(fig, out, "steps.png")
    # step-size sweep
    sw = d["step_size"]["sweep"]
    hs = [r["h"] for r in sw]
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    a1.semilogx(hs, [r["spectral_radius"] for r in sw], "o-")
    a1.axhline(1.0, color="k", lw=0.8)
    a1.set_ylabel("max |z|")
    for name in LOOPS:
        a2.semilogx(hs, [r[f"pm_deg_{name}"] for r in sw], "o-", label=name)
        a3.semilogx(hs, [r[f"ms_{name}"] for r in sw], "o-", label=name)
    a2.axhline(d["floors"]["pm_deg"], color="k", lw=0.8)
    a3.axhline(d["floors"]["ms"], color="k", lw=0.8)
    a3.set_yscale("log")
    a2.set_ylabel("PM (deg)")
    a3.set_ylabel("Ms")
    a3.set_xlabel("sample time h (s)")
    for a in (a1, a2, a3):
        a.axvline(d["step_size"]["h_stable"], color="r", lw=0.8)
        a.grid(True, which="both", alpha=0.3)
    a2.legend(fontsize=8)
    files["step_size"] = _save(fig, out, "step_size.png")
    # gain sweeps
    fig, axes = plt.subplots(2, 4, figsize=(14, 6))
    for k, (param, rows) in enumerate(d["gain_sweeps"].items()):
        ax = axes[0, k]
        for r in rows:
            pp = np.array(r["poles"])
            ax.plot(pp[:, 0], pp[:, 1], "x", label=f"x{fmt(r['factor'])}")
        ax.set_title(f"poles (v) vs {param}")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6)
        ax = axes[1, k]
        f = [r["factor"] for r in rows]
        ax.semilogx(f, [r["pm_deg"] for r in rows], "o-", label="PM (deg)")
        ax.semilogx(f, [10 * r["ms"] for r in rows], "s-", label="10 Ms")
        ax.semilogx(f, [1000 * r["h_stable"] for r in rows], "^-", label="h_stable (ms)")
        ax.set_xlabel(f"{param} factor")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6)
    files["gain_sweeps"] = _save(fig, out, "gain_sweeps.png")
    plt.close("all")
    return files


def _save(fig, out, name):
    fig.tight_layout()
    fig.savefig(out / name, dpi=110)
    return name


# ----------------------------------------------------------------------------------------
# Report


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def render(d, files):
    """report.md text from the dict of :func:`compute` (numbers only through :func:`fmt`)."""
    op, g, fl = d["operating_point"], d["gains"], d["floors"]
    out = [f"# Linear analysis of the velocity loop: {d['scenario']}", ""]
    out.append(f"Sample time h = {fmt(d['sample_time_s'])} s. Operating point: v = {fmt(op['v'])} m/s, "
               f"w = {fmt(op['w'])} rad/s, applied torque ({fmt(op['tau_right'])}, {fmt(op['tau_left'])}) N.m "
               f"(limit {fmt(op['tau_max'])} N.m, unsaturated), s = ({fmt(op['s_v'])}, {fmt(op['s_w'])}). "
               f"The tanh reaching term linearises to K = lambda1 k + lambda2 = ({fmt(op['K_v'])}, {fmt(op['K_w'])}) 1/s. "
               "The auxiliary system is inactive at the operating point: the applied torque equals the command, "
               "so its input is zero and its state decays at -K_eps. Derivations: docs/linear-analysis.md.")
    out.append("")
    out.append(_table(["c_v", "c_w", "lambda1", "lambda2", "k", "L_v", "L_w", "K_eps", "K_s"],
                      [[fmt(g[k]) for k in ("c_v", "c_w", "lambda1", "lambda2", "k_tanh", "L_v", "L_w", "k_eps", "k_s")]]))
    out += ["", "## Closed-loop poles", ""]
    rows = [["continuous (MIMO)", ", ".join(_fmt_pole(p) for p in d["poles"]["continuous"])],
            ["discrete (MIMO)", ", ".join(_fmt_pole(p) for p in d["poles"]["discrete"])],
            ["discrete max abs z", fmt(d["poles"]["discrete_spectral_radius"])]]
    for ch, pp in d["poles"].get("analytic", {}).items():
        rows.append([f"analytic, channel {ch}", ", ".join(_fmt_pole(p) for p in pp)])
    out.append(_table(["model", "poles"], rows))
    a = d["agreement"]
    out += ["", "Largest relative differences between the constructions of the loop: hand-built vs interconnect "
            f"{fmt(a['handbuilt_vs_interconnect'])} (continuous), {fmt(a['handbuilt_vs_interconnect_discrete'])} "
            f"(discrete); interconnect vs control.linearize of the nonlinear system {fmt(a['interconnect_vs_linearize'])}.",
            "", f"![pole-zero map]({files['pzmap']})", "", "## Loop gain at the plant input", "",
            "*as wired*: the controller's tau_applied input reads the torque the plant received, so a signal "
            "injected at the plant input drives the auxiliary state (what an injection test measures). "
            "*actuator*: tau_applied equals the command (an error inside the plant, e.g. a wrong mass, which "
            "the auxiliary system cannot see). Channels v and w are the decoupled acceleration-space loops; "
            "a wheel loop is cut at one wheel with the other closed; both = both wheels cut at once. "
            "Gain margins: upper = factor of gain increase to instability, lower = factor of decrease.", ""]
    hdr = ["loop", "cut", "GM up", "at (rad/s)", "GM down", "at (rad/s)", "PM (deg)", "w_gc (rad/s)", "Ms",
           "disk margin", "disk GM (dB)", "disk PM (deg)", "bandwidth (rad/s)"]
    rows = []
    for name in LOOPS:
        for cut in ("v", "w", "v_discrete", "w_discrete", "right_wheel", "left_wheel"):
            m = d["loops"][name][cut]
            rows.append([name, cut] + [fmt(m[k]) for k in ("gm_upper", "w_gm_upper", "gm_lower", "w_gm_lower", "pm_deg",
                                                            "w_gc", "ms", "disk_margin", "disk_gm", "disk_pm_deg",
                                                            "bandwidth")])
    out.append(_table(hdr, rows))
    out += ["", f"Bandwidth is where |T| = |L/(1+L)| falls {fmt(d['bandwidth_db'])} dB below its DC gain.", "",
            "MIMO, both wheels cut (disk margin from the unstructured bound on S - I/2, because MIMO "
            "ct.disk_margins needs slycot):", ""]
    rows = []
    for name in LOOPS:
        for cut in ("both", "both_discrete"):
            m = d["loops"][name][cut]
            rows.append([name, cut] + [fmt(m[k]) for k in ("ms_sigma", "w_ms", "mt_sigma", "disk_margin", "disk_gm",
                                                            "disk_pm_deg")])
    out.append(_table(["loop", "cut", "max sigma(S)", "at (rad/s)", "max sigma(T)", "disk margin", "disk GM (dB)",
                       "disk PM (deg)"], rows))
    if "whole_loop" in d:
        wl = d["whole_loop"]
        out += ["", "## Whole loop: the kinematic law closed", "",
                "The velocity loop above treats the kinematic law's nu_r and nu_r' as inputs. Along a constant-"
                "curvature reference the robot-frame error dynamics are time-invariant, so the whole loop "
                "(x_e, y_e, theta_e, phi1, phi2 and the velocity loop) linearises to an LTI system; its loop gain "
                "per channel is cut at the plant input with the other channel closed (what an injection measures). "
                f"Largest stable step of the whole discrete loop: {fmt(wl['h_stable'])} s; discrete max abs z at h: "
                f"{fmt(wl['discrete_spectral_radius'])}.", ""]
        out.append(_table(["model", "poles"],
                          [["continuous (whole loop)", ", ".join(_fmt_pole(p) for p in wl["poles"])]]))
        out.append("")
        rows = []
        for name in LOOPS:
            for cut in ("v", "w", "v_discrete", "w_discrete"):
                m = wl["loops"][name][cut]
                rows.append([name, cut] + [fmt(m[k]) for k in ("gm_upper", "w_gm_upper", "gm_lower", "w_gm_lower",
                                                                "pm_deg", "w_gc", "ms", "disk_margin", "disk_gm",
                                                                "disk_pm_deg", "bandwidth")])
        out.append(_table(hdr, rows))
    out += ["", f"![Bode of L, S, T]({files['bode']})", "", f"![Nyquist]({files['nyquist']})", "",
            "## Step responses (linear)", "",
            "Reference step: r -> nu with the feedforward r' = 0; disturbance step: a torque step at the plant "
            "input -> the command q_c (the law learning the disturbance). For a single-input loop both are "
            "T = L/(1+L), so their step_info agrees; the peak velocity error is for the disturbance step.", ""]
    rows = []
    for ch in linear.CHANNELS:
        for kind in ("continuous", "discrete"):
            s = d["steps"][ch][kind]
            rows.append([ch, kind] + [fmt(s[k]) for k in ("ref_RiseTime", "ref_SettlingTime", "ref_Overshoot",
                                                         "dist_RiseTime", "dist_SettlingTime", "dist_Overshoot",
                                                         "dist_peak_error", "dist_peak_error_time")])
    out.append(_table(["channel", "model", "ref rise (s)", "ref settle (s)", "ref overshoot (%)", "dist rise (s)",
                       "dist settle (s)", "dist overshoot (%)", "peak error per unit step", "at (s)"], rows))
    st = d["step_size"]
    out += ["", "## Sample/communication step", "",
            f"Largest stable step: {fmt(st['h_stable'])} s (bisection on the spectral radius of the discrete loop); "
            f"the forward-Euler limit of the continuous poles predicts {fmt(st['h_stable_euler'])} s. "
            f"Largest step meeting the floors PM >= {fmt(fl['pm_deg'])} deg and Ms <= {fmt(fl['ms'])}: "
            f"{fmt(st['h_floor_as_wired'])} s as wired, {fmt(st['h_floor_actuator'])} s for the actuator loop.", ""]
    out.append(_table(["h (s)", "max abs z", "PM as wired", "Ms as wired", "PM actuator", "Ms actuator"],
                      [[fmt(r["h"]), fmt(r["spectral_radius"]), fmt(r["pm_deg_as_wired"]), fmt(r["ms_as_wired"]),
                        fmt(r["pm_deg_actuator"]), fmt(r["ms_actuator"])] for r in st["sweep"]]))
    out += ["", f"![step-size sweep]({files['step_size']})", "", "## Gain sweeps (channel v, as wired)", ""]
    rows = []
    for param, rs in d["gain_sweeps"].items():
        for r in rs:
            rows.append([param, fmt(r["factor"]), fmt(r["value"]), ", ".join(_fmt_pole(p) for p in r["poles"]),
                         fmt(r["pm_deg"]), fmt(r["gm_upper"]), fmt(r["gm_lower"]), fmt(r["ms"]), fmt(r["bandwidth"]),
                         fmt(r["h_stable"])])
    out.append(_table(["gain", "factor", "value", "closed-loop poles", "PM (deg)", "GM up", "GM down", "Ms",
                       "bandwidth (rad/s)", "h_stable (s)"], rows))
    nl = d["nonlinear"]
    out += ["", f"![gain sweeps]({files['gain_sweeps']})", "",
            f"## Linear vs nonlinear ({d['backend']})", "",
            "The scenario started on its reference at steady state, disturbances off; responses are an injected "
            "run minus an uninjected one. Step: a torque step at the plant input of the given size in "
            "acceleration units; error = max over samples of |q_c nonlinear - q_c linear| / step.", ""]
    out.append(_table(["channel", "step", "linear model", "max error / step", "nu: max error / peak",
                       "velocity loop only: max error / step", "velocity loop only: nu error / peak", "saturated"],
                      [[ch, fmt(r["amplitude"]), "whole loop" if r["whole_loop"] else "velocity loop",
                        fmt(r["max_error_ratio"]), fmt(r["nu_error_ratio"]), fmt(r["max_error_ratio_velocity_loop"]),
                        fmt(r["nu_error_ratio_velocity_loop"]), fmt(r["saturated"])] for ch, r in nl["step"].items()]))
    out += ["", f"![linear vs nonlinear steps]({files['steps']})", "",
            "Frequency response of L (as wired) from sinusoidal injections, against the discrete linear whole "
            "loop (kinematic law closed), with the velocity loop alone for comparison:", ""]
    rows = []
    for ch, rs in nl["frequency"].items():
        for r in rs:
            rows.append([ch] + [fmt(r[k]) for k in ("omega", "gain_db_measured", "gain_db_linear", "gain_error_db",
                                                     "phase_deg_measured", "phase_deg_linear", "phase_error_deg",
                                                     "gain_db_velocity_loop", "phase_deg_velocity_loop")])
    out.append(_table(["channel", "w (rad/s)", "gain meas (dB)", "gain lin (dB)", "error (dB)", "phase meas (deg)",
                       "phase lin (deg)", "error (deg)", "velocity loop only: gain (dB)",
                       "velocity loop only: phase (deg)"], rows))
    out += ["", "Stability around the predicted largest step (torque pulse at t = 0; growth = peak deviation over "
            "the last fifth / first fifth of the run):", ""]
    out.append(_table(["factor", "h (s)", "max abs z (velocity loop)", "max abs z (whole loop)", "growth", "saturated",
                       "final deviation"],
                      [[fmt(r["factor"]), fmt(r["h"]), fmt(r["spectral_radius"]),
                        fmt(r.get("spectral_radius_whole_loop")), fmt(r["growth"]), fmt(r["saturated"]),
                        fmt(r["final_deviation"])] for r in nl["stability"]]))
    out.append("")
    return "\n".join(out)


def _json_safe(x):
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
    return x


def analyze(scenario="paper-circle", out="results/analysis", quick=False, backend="fmu"):
    """Write report.md, linear.json and the figures of the velocity-loop analysis into ``out``.

    Parameters
    ----------
    scenario : str or cosim.scenario.Scenario
    out : path
    quick : bool
        Fewer sweep points and shorter nonlinear checks.
    backend : {'fmu', 'inprocess'} or callable
        Simulation backend of the nonlinear checks (default: the FMUs, see :func:`resolve_backend`).

    Returns
    -------
    dict
        The content of linear.json.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    d = compute(scenario, quick=quick, backend=backend)
    files = _figures(d, linear.loop_model(scenario), out)
    d["figures"] = files
    (out / "report.md").write_text(render(d, files))
    (out / "linear.json").write_text(json.dumps(_json_safe(d), indent=1) + "\n")
    log.info("wrote %s", out / "report.md")
    return d
