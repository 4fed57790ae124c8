"""The figures of the linear-analysis report: Bode, Nyquist, pole-zero maps, steps, step-size and gain sweeps."""


import numpy as np

from .channel import channel_loop_gain
from .loop import CHANNELS
from .merit import frequency_grid
from .summary import LOOPS, fmt
from .two_wheel import mimo_closed_loop
from .whole_loop import full_loop_gain


def draw_figures(d, lm, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = {}
    omega = frequency_grid(0)
    # Bode of L, S, T for channel v (velocity loop), and L of the whole loop per channel with the measured points
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for name, aux_path, style in (("as wired", True, "-"), ("actuator", False, "--")):
        L = channel_loop_gain(lm, 0, aux_path=aux_path)
        Lw = np.squeeze(L(1j * omega))
        S = 1.0 / (1.0 + Lw)
        T = Lw * S
        for val, lab, col in ((Lw, "L", "C0"), (S, "S", "C1"), (T, "T", "C2")):
            ax_m.semilogx(omega, 20 * np.log10(np.abs(val)), style, color=col, label=f"{lab} v ({name})")
        ax_p.semilogx(omega, np.degrees(np.unwrap(np.angle(Lw))), style, color="C0", label=f"L v ({name})")
    whole = "whole_loop" in d
    for ch, rows in d["nonlinear"]["frequency"].items():
        col, marker = ("C3", "x") if ch == "v" else ("C4", "+")
        j = CHANNELS.index(ch)
        Lwhole = full_loop_gain(lm, j, aux_path=True) if whole else channel_loop_gain(lm, j)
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
        Lw = np.squeeze(channel_loop_gain(lm, 0, aux_path=aux_path)(1j * np.logspace(0, 4, 3000)))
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
    cl = mimo_closed_loop(lm)
    p = np.array([complex(*x) for x in d["poles"]["continuous"]])
    ax_c.plot(p.real, p.imag, "kx", label="closed-loop poles")
    z = channel_loop_gain(lm, 0).zeros()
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
        first = a is a1
        a.axvline(d["step_size"]["h_stable"], color="r", lw=0.8,
                  label="largest stable step (small signal)" if first else None)
        a.axvline(d["step_size"]["h_bound_torque_limit"], color="r", lw=0.8, ls="--",
                  label="largest sample period under the torque limit" if first else None)
        a.grid(True, which="both", alpha=0.3)
    a1.legend(fontsize=8)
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
