"""The figures of the linear-analysis report: Bode of L, sensitivities, Nyquist, pole-zero maps, steps,
step-size and gain sweeps. Each axis holds one quantity with its unit, every line has a legend entry,
and the phase of L is unwrapped onto the branch where its gain crossover lies in (-360, 0] deg, so the
phase margin is read against the -180 deg line.

Each figure is drawn from the analysis' dict and the curves of :func:`cosim.linear.curves.curves`
(frequency responses, zeros) alone: this module imports neither python-control nor the models, so the
painter's processes draw the figures without loading them (:func:`cosim.linear.curves.draw_figures`).
"""

import numpy as np
from matplotlib import colormaps

from ..records import drawing
from ..records.drawing import GUIDE, LIMIT
from .formats import LOOPS, fmt

WIRINGS = (("as wired", "-"), ("actuator", "--"))  # the responses of curves() in this order


def _wirings(responses):
    """(label, line style, L(j omega)) of channel v for each wiring (``responses`` in the order of WIRINGS);
    wirings whose loop gains are the same (the auxiliary system not fed by the measured torque: it cannot
    see a torque injected at the plant) are one curve, named together."""
    by_name = dict(zip((name for name, _ in WIRINGS), responses))
    styles = dict(WIRINGS)
    groups = drawing.coinciding({name: np.stack([r.real, r.imag]) for name, r in by_name.items()}, resolution=1e-9)
    return [(" = ".join(names) + (", the same loop" if len(names) > 1 else ""), styles[names[0]],
             by_name[names[0]]) for names, _ in groups]


def crossover_branch(omega, response):
    """Gain (dB) and phase (deg) of a frequency response, the phase unwrapped and shifted by whole turns
    so that at the first gain crossover (or, without one, at the lowest frequency) it lies in (-360, 0]."""
    gain = 20 * np.log10(np.abs(response))
    phase = np.degrees(np.unwrap(np.angle(response)))
    crossing = np.flatnonzero((gain[:-1] >= 0) & (gain[1:] < 0))
    at = phase[crossing[0]] if crossing.size else phase[0]
    return gain, phase - 360.0 * np.ceil(at / 360.0)


MAGNITUDE_DB = (-40.0, 80.0)  # the frame of |L|: its crossover region; a loop gain beyond is marked at the edge


def bode(d, curves, path):
    """|L| in a frame around the crossover (the part of a curve beyond it marked at the edge with its extreme) and
    the phase; the 0 dB and -180 deg lines in the style of guides, not of a curve."""
    omega = curves["omega"]
    fig, ((ax_m,), (ax_p,)) = drawing.figure(2, 1, size=(10.0, 7.0), sharex=True)
    drawn = []  # (label, colour, gain in dB): the magnitude beyond the frame is marked at its edge
    for name, style, response in _wirings(curves["wirings"]):
        gain, phase = crossover_branch(omega, response)
        label = f"L v, velocity loop ({name})"
        ax_m.plot(omega, gain, style, color="tab:blue", lw=1.5, label=label)
        ax_p.plot(omega, phase, style, color="tab:blue", lw=1.5)
        drawn.append((label, "tab:blue", gain))
    whole = "whole_loop" in d
    for ch, rows in d["nonlinear"]["frequency"].items():
        colour, marker = ("tab:red", "x") if ch == "v" else ("tab:purple", "+")
        gain, phase = crossover_branch(omega, curves["channels"][ch])
        label = f"L {ch}, {'whole loop' if whole else 'velocity loop'} (as wired)"
        ax_m.plot(omega, gain, ":", color=colour, lw=1.8, label=label)
        ax_p.plot(omega, phase, ":", color=colour, lw=1.8)
        drawn.append((label, colour, gain))
        w = np.array([r["omega"] for r in rows])
        measured = np.array([r["phase_deg_measured"] for r in rows])
        on_branch = np.interp(np.log(w), np.log(omega), phase)
        measured = measured + 360.0 * np.round((on_branch - measured) / 360.0)  # the linear curve's branch
        ax_m.plot(w, [r["gain_db_measured"] for r in rows], marker, color="black", ms=9, mew=1.6,
                  label=f"L {ch} measured through the {d['backend'].replace('_backend', '')} backend")
        ax_p.plot(w, measured, marker, color="black", ms=9, mew=1.6)
    gains = np.array([gain for _, _, gain in drawn])
    low, high = MAGNITUDE_DB
    drawing.mark_off_scale(ax_m, omega, gains.max(axis=0), "|L|", "black", "dB", (-np.inf, high), x_name="w",
                           x_unit="rad/s")
    drawing.mark_off_scale(ax_m, omega, gains.min(axis=0), "|L|", "black", "dB", (low, np.inf), x_name="w",
                           x_unit="rad/s")
    ax_m.axhline(0.0, **{**GUIDE, "label": "0 dB: the gain crossover"})
    ax_p.axhline(-180.0, **{**GUIDE, "label": "-180 deg: the phase margin is the distance to it at the crossover"})
    ax_m.set(ylim=MAGNITUDE_DB, ylabel="|L| (dB)", title=f"Loop gain L at the plant input ({d['scenario']})")
    ax_p.set(ylabel="phase of L (deg)", xlabel="frequency (rad/s)")
    for ax in (ax_m, ax_p):
        ax.set_xscale("log")
        ax.grid(True, which="both", alpha=0.3)
    drawing.legend_below(fig, (ax_m, ax_p), ncol=2)
    return drawing.save(fig, path)


def sensitivity(d, curves, path):
    omega = curves["omega"]
    fig, ((ax,),) = drawing.figure(size=(10.0, 4.2))
    for name, style, L in _wirings(curves["wirings"]):
        S = 1.0 / (1.0 + L)
        ax.plot(omega, 20 * np.log10(np.abs(S)), style, color="tab:orange", lw=1.5, label=f"|S| v ({name})")
        ax.plot(omega, 20 * np.log10(np.abs(L * S)), style, color="tab:green", lw=1.5, label=f"|T| v ({name})")
    ms = d["floors"]["ms"]
    ax.axhline(20 * np.log10(ms), **{**LIMIT, "label": f"Ms floor {fmt(ms)} ({fmt(20 * np.log10(ms))} dB)"})
    ax.set(xscale="log", ylim=(-40, 15), xlabel="frequency (rad/s)", ylabel="gain (dB)",
           title=f"Sensitivity S = 1/(1 + L) and T = L/(1 + L), channel v ({d['scenario']})")
    ax.grid(True, which="both", alpha=0.3)
    drawing.legend_outside(ax)
    return drawing.save(fig, path)


def nyquist(d, curves, path):
    fig, ((ax,),) = drawing.figure(size=(9.0, 5.6))
    for (name, style, L), colour in zip(_wirings(curves["nyquist"]), ("tab:blue", "tab:green")):
        ax.plot(L.real, L.imag, style, color=colour, lw=1.5, label=f"L v ({name}), w from 1 rad/s up")
        ax.plot(L.real, -L.imag, style, color=colour, lw=0.8, alpha=0.4, label="its mirror (negative w)")
    t = np.linspace(0, 2 * np.pi, 200)
    ms = d["floors"]["ms"]
    ax.plot(-1 + np.cos(t) / ms, np.sin(t) / ms, color=LIMIT["color"], ls=":",
            label=f"|1 + L| = 1/{fmt(ms)}: outside, |S| < {fmt(ms)} (Ms floor)")
    ax.plot([-1], [0], "+", color="black", ms=14, mew=2, label="critical point -1")
    ax.set(xlim=(-4, 2), ylim=(-3, 3), xlabel="Re L", ylabel="Im L", title="Nyquist of L, channel v, near -1")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    drawing.legend_right(fig, *ax.get_legend_handles_labels())
    return drawing.save(fig, path)


def _fit_plane(ax, points, extra=(), pad=0.15):
    """Limits around ``points`` (complex); ``extra`` points outside them are marked at the edge with their value."""
    points = np.asarray(points, dtype=complex)
    re0, re1, im0, im1 = points.real.min(), points.real.max(), points.imag.min(), points.imag.max()
    span = max(re1 - re0, im1 - im0, 1e-9)
    box = (re0 - pad * span, re1 + pad * span, im0 - pad * span, im1 + pad * span)
    ax.set(xlim=box[:2], ylim=box[2:])
    for p in extra:
        if not (box[0] <= p.real <= box[1] and box[2] <= p.imag <= box[3]):
            x, y = min(max(p.real, box[0]), box[1]), min(max(p.imag, box[2]), box[3])
            ax.annotate(f"zero at {fmt(p.real)}{'' if p.imag == 0 else f' {fmt(p.imag)}j'} (off the frame)",
                        (x, y), xytext=(-8 if x == box[1] else 8, 12), textcoords="offset points", fontsize=8,
                        ha="right" if x == box[1] else "left", arrowprops={"arrowstyle": "->", "color": "tab:blue"})


def pzmap(d, curves, path):
    fig, ((ax_c, ax_d),) = drawing.figure(1, 2, size=(12.0, 5.0))
    p = np.array([complex(*x) for x in d["poles"]["continuous"]])
    z = np.asarray(curves["zeros"], dtype=complex)
    ax_c.plot(p.real, p.imag, "x", color="black", ms=9, mew=1.6, label="closed-loop poles")
    ax_c.plot(z.real, z.imag, "o", mfc="none", color="tab:blue", ms=8, label="zeros of L (v)")
    _fit_plane(ax_c, np.concatenate([p, [0j]]), extra=z)
    ax_c.axvline(0.0, color="gray", lw=0.8)
    ax_c.set(title="continuous", xlabel="Re (1/s)", ylabel="Im (1/s)")
    pd = np.array([complex(*x) for x in d["poles"]["discrete"]])
    ax_d.plot(pd.real, pd.imag, "x", color="black", ms=9, mew=1.6, label="closed-loop poles")
    t = np.linspace(0, 2 * np.pi, 4000)
    ax_d.plot(np.cos(t), np.sin(t), color=LIMIT["color"], ls=":", label="unit circle: stable inside")
    _fit_plane(ax_d, np.concatenate([pd, [1 + 0j]]))
    ax_d.set(title=f"discrete, h = {fmt(d['sample_time_s'])} s", xlabel="Re z", ylabel="Im z")
    for ax in (ax_c, ax_d):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    return drawing.save(fig, path)


def steps(d, curves, path):
    steps = d["nonlinear"]["step"]
    fig, axes = drawing.figure(1, len(steps), size=(12.0, 4.2))
    for ax, (ch, r) in zip(axes[0], steps.items()):
        s, a = r["series"], r["amplitude"]
        ax.plot(s["time"], np.array(s["qc_linear"]) / a, color="tab:blue", lw=3, alpha=0.5,
                label=f"linear ({'whole loop' if r['whole_loop'] else 'velocity loop'}, discrete)")
        ax.plot(s["time"], np.array(s["qc_nonlinear"]) / a, "--", color="black", lw=1.2,
                label=f"nonlinear ({d['backend']}); they coincide: largest difference {fmt(r['max_error_ratio'])}")
        ax.set(title=f"channel {ch}", xlabel="time (s)", ylabel="q_c per unit step")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    drawing.suptitle(fig, "Command q_c after a torque step at the plant input")
    return drawing.save(fig, path)


def step_size(d, curves, path):
    st = d["step_size"]
    sweep = st["sweep"]
    hs = np.array([r["h"] for r in sweep])
    radius = np.array([r["spectral_radius"] for r in sweep])
    stable = radius < 1.0
    fig, ((a1,), (a2,), (a3,)) = drawing.figure(3, 1, size=(9.5, 8.5), sharex=True)
    a1.plot(hs, radius, "o-", color="black", label="max |z| of the discrete loop")
    a1.axhline(1.0, **{**LIMIT, "label": "|z| = 1: the stability limit"})
    for ax, key in ((a2, "pm_deg"), (a3, "ms")):
        curves = {name: np.array([r[f"{key}_{name}"] for r, ok in zip(sweep, stable) if ok]) for name in LOOPS}
        for (names, _), colour in zip(drawing.coinciding(curves, resolution=1e-9), ("tab:blue", "tab:green")):
            ax.plot(hs[stable], curves[names[0]], "o-", color=colour,
                    label=" = ".join(n.replace("_", " ") for n in names) + (", the same" if len(names) > 1 else ""))
    pm = [r[f"pm_deg_{name}"] for name in LOOPS for r, ok in zip(sweep, stable) if ok]
    limits = (max(min(pm), d["floors"]["pm_deg"] - 60.0), max(pm) + 5.0)  # a margin next to instability is no scale
    for name, colour in zip(LOOPS, ("tab:blue", "tab:green")):
        drawing.mark_off_scale(a2, hs[stable], [r[f"pm_deg_{name}"] for r, ok in zip(sweep, stable) if ok],
                               name.replace("_", " "), colour, "deg", limits, x_unit="s", x_name="h")
    a2.set_ylim(*limits)
    a2.axhline(d["floors"]["pm_deg"], **{**LIMIT, "label": f"floor {fmt(d['floors']['pm_deg'])} deg"})
    a3.axhline(d["floors"]["ms"], **{**LIMIT, "label": f"floor {fmt(d['floors']['ms'])}"})
    drawing.log_axis(a3.yaxis)
    a1.set_ylabel("max |z|")
    a2.set_ylabel("phase margin, discrete (deg)")
    a3.set(ylabel="Ms, discrete, log scale", xlabel="sample time h (s)")
    drawing.suptitle(fig, f"Stability and margins against the step ({d['scenario']}); margins drawn where the loop "
                          "is stable")
    for a in (a1, a2, a3):
        a.set_xscale("log")
        a.axvline(st["h_stable"], color="tab:red", lw=1.2,
                  label=f"largest stable step {fmt(st['h_stable'])} s (small signal)")
        a.axvline(st["h_bound_torque_limit"], color="tab:red", lw=1.2, ls="--",
                  label=f"largest sample period under the torque limit {fmt(st['h_bound_torque_limit'])} s")
        a.axvline(d["sample_time_s"], color="gray", lw=1.2, ls="--",
                  label=f"the scenario's step {fmt(d['sample_time_s'])} s")
        a.grid(True, which="both", alpha=0.3)
        drawing.legend_outside(a)
    return drawing.save(fig, path)


def gain_sweeps(d, curves, path):
    sweeps = d["gain_sweeps"]
    rows = (("PM, continuous (deg)", "pm_deg", 1.0), ("Ms, continuous", "ms", 1.0),
            ("largest stable step (ms)", "h_stable", 1e3))
    floors = {key: d["floors"][key] for key in ("pm_deg", "ms")}
    fig, axes = drawing.figure(1 + len(rows), len(sweeps), size=(3.4 * len(sweeps) + 1.0, 11.0))
    factors = sorted({r["factor"] for rs in sweeps.values() for r in rs})
    colours = dict(zip(factors, colormaps["viridis"](np.linspace(0, 0.9, len(factors)))))
    for k, (param, rs) in enumerate(sweeps.items()):
        for r in rs:
            pp = np.array(r["poles"])
            axes[0, k].plot(pp[:, 0], pp[:, 1], "x", color=colours[r["factor"]], ms=8, mew=1.5,
                            label=f"x{fmt(r['factor'])}")
        axes[0, k].set(title=f"{param}: closed-loop poles (v)", xlabel="Re (1/s)")
        f = [r["factor"] for r in rs]
        for (title, key, scale), ax in zip(rows, axes[1:, k]):
            values = np.array([scale * r[key] for r in rs])
            ax.plot(f, values, "o-", color="black")
            ax.ticklabel_format(axis="y", useOffset=False)
            if np.ptp(values) < 1e-6 * np.abs(values).max():  # constant: a frame around it, not around float noise
                ax.set_ylim(0.8 * values.min(), 1.2 * values.max())
            if key in floors:
                ax.axhline(floors[key], **LIMIT)
            ax.axvline(1.0, color="gray", lw=0.8, ls="--")
            ax.set_xscale("log")
            ax.set_xticks(f, [fmt(x) for x in f])
            ax.minorticks_off()
        axes[-1, k].set_xlabel(f"factor on {param}")
    for ax, (title, _, _) in zip(axes[:, 0], (("Im (1/s)", None, None),) + rows):
        ax.set_ylabel(title)
    for ax in axes.ravel():
        ax.grid(True, alpha=0.3)
    drawing.legend_right(fig, *axes[0, 0].get_legend_handles_labels(), title="factor")
    drawing.suptitle(fig, f"Gain sweeps, channel v as wired ({d['scenario']}); red dotted: the floors, grey dashed: "
                          "the scenario's gains")
    return drawing.save(fig, path)
