"""The linear-analysis report: ``analyze()`` writes report.md, linear.json and PNG figures.

Every number in report.md is formatted by :func:`fmt` from the dict that is written to
linear.json, so the two agree by construction (tests/cosim/test_linear.py checks it).
"""

import json
import logging
import math
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from ..config import scenario as scenarios
from ..records.painter import Painter
from .curves import FIGURES, draw_figures
from .laws import laws_of, side_by_side
from .loop import CHANNELS
from . import verdict
from .formats import LOOPS, fmt, fmt_pole
from .summary import compute

log = logging.getLogger(__name__)


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _cut(cut):
    """A cut of the loop gain tables, saying whether its loop is the continuous or the discrete one."""
    loop, discrete = cut.removesuffix("_discrete"), cut.endswith("_discrete")
    return f"{loop.replace('_', ' ')}, {'discrete' if discrete else 'continuous'}"


def render(d, files, level="#"):
    """report.md text of one law from the dict of :func:`compute` (numbers only through :func:`fmt`);
    ``level`` is the Markdown heading of its title, its sections one level below."""
    op, g, fl = d["operating_point"], d["gains"], d["floors"]
    h2 = level + "#"
    out = [f"{level} The {d['law']} law", ""]
    if d["frozen"] is not None:
        f = d["frozen"]
        out += [f"The reference's (v_d, w_d) vary: the analysis and its checks are at the frozen point with the "
                f"slowest kinematic modes, v_d = {fmt(f['v_d'])} m/s, w_d = {fmt(f['w_d'])} rad/s, on the {f['kind']} "
                "with that speed and turn rate (an indication for the varying reference, not a proof).", ""]
    if "verdict" in d:
        out += verdict.render(d["verdict"], fl)
    out.append(f"Sample time h = {fmt(d['sample_time_s'])} s. Operating point: v = {fmt(op['v'])} m/s, "
               f"w = {fmt(op['w'])} rad/s, applied torque ({fmt(op['tau_right'])}, {fmt(op['tau_left'])}) N.m "
               f"(limit {fmt(op['tau_max'])} N.m, unsaturated), s = ({fmt(op['s_v'])}, {fmt(op['s_w'])}). "
               f"The tanh reaching term linearises to K = lambda1 k + lambda2 = ({fmt(op['K_v'])}, {fmt(op['K_w'])}) 1/s. "
               "The auxiliary system is inactive at the operating point: the applied torque equals the command, "
               "so its input is zero and its state decays at -K_eps. Derivations: docs/linear-analysis.md.")
    out.append("")
    out.append(_table(["c_v", "c_w", "lambda1", "lambda2", "k", "L_v", "L_w", "K_eps", "K_s"],
                      [[fmt(g[k]) for k in ("c_v", "c_w", "lambda1", "lambda2", "k_tanh", "L_v", "L_w", "k_eps", "k_s")]]))
    out += ["", f"{h2} Closed-loop poles", ""]
    rows = [["continuous (MIMO)", ", ".join(fmt_pole(p) for p in d["poles"]["continuous"])],
            ["discrete (MIMO)", ", ".join(fmt_pole(p) for p in d["poles"]["discrete"])],
            ["discrete max abs z", fmt(d["poles"]["discrete_spectral_radius"])]]
    for ch, pp in d["poles"].get("analytic", {}).items():
        rows.append([f"analytic, channel {ch}", ", ".join(fmt_pole(p) for p in pp)])
    out.append(_table(["model", "poles"], rows))
    a = d["agreement"]
    out += ["", "Largest relative differences between the constructions of the loop: hand-built vs interconnect "
            f"{fmt(a['handbuilt_vs_interconnect'])} (continuous), {fmt(a['handbuilt_vs_interconnect_discrete'])} "
            f"(discrete); interconnect vs control.linearize of the nonlinear system {fmt(a['interconnect_vs_linearize'])}.",
            "", f"![pole-zero map]({files['pzmap']})", "", f"{h2} Loop gain at the plant input", "",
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
            rows.append([name, _cut(cut)] + [fmt(m[k]) for k in ("gm_upper", "w_gm_upper", "gm_lower", "w_gm_lower",
                                                                  "pm_deg", "w_gc", "ms", "disk_margin", "disk_gm",
                                                                  "disk_pm_deg", "bandwidth")])
    out.append(_table(hdr, rows))
    out += ["", f"Bandwidth is where |T| = |L/(1+L)| falls {fmt(d['bandwidth_db'])} dB below its DC gain.", "",
            "MIMO, both wheels cut (disk margin from the unstructured bound on S - I/2, because MIMO "
            "ct.disk_margins needs slycot):", ""]
    rows = []
    for name in LOOPS:
        for cut in ("both", "both_discrete"):
            m = d["loops"][name][cut]
            rows.append([name, _cut(cut)] + [fmt(m[k]) for k in ("ms_sigma", "w_ms", "mt_sigma", "disk_margin",
                                                                  "disk_gm", "disk_pm_deg")])
    out.append(_table(["loop", "cut", "max sigma(S)", "at (rad/s)", "max sigma(T)", "disk margin", "disk GM (dB)",
                       "disk PM (deg)"], rows))
    km = d["kinematic_modes"]
    frozen = ", the frozen reference point with the slowest mode" if km["frozen"] else ""
    out += ["", f"{h2} Kinematic modes (velocity loop ideal)", "",
            "The kinematic law linearised with nu = nu_r at (v_d, w_d) = "
            f"({fmt(km['v_d'])} m/s, {fmt(km['w_d'])} rad/s){frozen}. "
            f"Its trace is {fmt(km['trace'])} whatever k1, k2, k3 (minus the filter rates beta1 + beta2), so the "
            f"slowest mode decays at most at {fmt(km['decay_bound'])} 1/s. These are the slow modes of the whole loop "
            "(docs/linear-analysis.md).", ""]
    out.append(_table(["mode (1/s)", "frequency (rad/s)", "damping", "time constant (s)"],
                      [[f"{fmt(m['real'])} +- {fmt(m['imag'])}j" if m["imag"] else fmt(m["real"]),
                        fmt(m["frequency_radps"]), fmt(m["damping"]), fmt(m["time_constant_s"])] for m in km["modes"]]))
    if "whole_loop" in d:
        wl = d["whole_loop"]
        out += ["", f"{h2} Whole loop: the kinematic law closed", "",
                "The velocity loop above treats the kinematic law's nu_r and nu_r' as inputs. Along a constant-"
                "curvature reference the robot-frame error dynamics are time-invariant, so the whole loop "
                "(x_e, y_e, theta_e, phi1, phi2 and the velocity loop) linearises to an LTI system; its loop gain "
                "per channel is cut at the plant input with the other channel closed (what an injection measures). "
                f"Largest stable step of the whole discrete loop: {fmt(wl['h_stable'])} s; discrete max abs z at h: "
                f"{fmt(wl['discrete_spectral_radius'])}.", ""]
        out.append(_table(["model", "poles"],
                          [["continuous (whole loop)", ", ".join(fmt_pole(p) for p in wl["poles"])]]))
        out.append("")
        rows = []
        for name in LOOPS:
            for cut in ("v", "w", "v_discrete", "w_discrete"):
                m = wl["loops"][name][cut]
                rows.append([name, _cut(cut)] + [fmt(m[k]) for k in (
                    "gm_upper", "w_gm_upper", "gm_lower", "w_gm_lower", "pm_deg", "w_gc", "ms", "disk_margin",
                    "disk_gm", "disk_pm_deg", "bandwidth")])
        out.append(_table(hdr, rows))
    out += ["", f"![Bode of L]({files['bode']})", "", f"![S and T]({files['sensitivity']})", "",
            f"![Nyquist]({files['nyquist']})", "",
            f"{h2} Step responses (linear)", "",
            "Reference step: r -> nu with the feedforward r' = 0; disturbance step: a torque step at the plant "
            "input -> the command q_c (the law learning the disturbance). For a single-input loop both are "
            "T = L/(1+L), so their step_info agrees; the peak velocity error is for the disturbance step.", ""]
    rows = []
    for ch in CHANNELS:
        for kind in ("continuous", "discrete"):
            s = d["steps"][ch][kind]
            rows.append([ch, kind] + [fmt(s[k]) for k in ("ref_RiseTime", "ref_SettlingTime", "ref_Overshoot",
                                                         "dist_RiseTime", "dist_SettlingTime", "dist_Overshoot",
                                                         "dist_peak_error", "dist_peak_error_time")])
    out.append(_table(["channel", "model", "ref rise (s)", "ref settle (s)", "ref overshoot (%)", "dist rise (s)",
                       "dist settle (s)", "dist overshoot (%)", "peak error per unit step", "at (s)"], rows))
    st = d["step_size"]
    out += ["", f"{h2} Sample/communication step", "",
            f"Largest stable step: {fmt(st['h_stable'])} s (bisection on the spectral radius of the discrete loop); "
            f"the forward-Euler limit of the continuous poles predicts {fmt(st['h_stable_euler'])} s. "
            f"Largest step meeting the floors PM >= {fmt(fl['pm_deg'])} deg and Ms <= {fmt(fl['ms'])}: "
            f"{fmt(st['h_floor_as_wired'])} s as wired, {fmt(st['h_floor_actuator'])} s for the actuator loop.", "",
            f"Largest sample period under the torque limit: {fmt(st['h_bound_torque_limit'])} s, set by the "
            f"{st['h_bound_torque_limit_set_by']}: the controller's own bound (the FMU's output step.max, "
            "which warns once about a longer step), derived for the loop with the tanh slope anywhere in "
            "[0, lambda1 k] and the saturation and its anti-windup hold (docs/derivation.md, 'The largest "
            "sample period'). The small-signal step above holds only near the operating point.", ""]
    out.append(_table(["h (s)", "max abs z", "PM as wired, discrete (deg)", "Ms as wired, discrete",
                       "PM actuator, discrete (deg)", "Ms actuator, discrete"],
                      [[fmt(r["h"]), fmt(r["spectral_radius"]), fmt(r["pm_deg_as_wired"]), fmt(r["ms_as_wired"]),
                        fmt(r["pm_deg_actuator"]), fmt(r["ms_actuator"])] for r in st["sweep"]]))
    out += ["", f"![step-size sweep]({files['step_size']})", "", f"{h2} Gain sweeps (channel v, as wired)", ""]
    rows = []
    for param, rs in d["gain_sweeps"].items():
        for r in rs:
            rows.append([param, fmt(r["factor"]), fmt(r["value"]), ", ".join(fmt_pole(p) for p in r["poles"]),
                         fmt(r["pm_deg"]), fmt(r["gm_upper"]), fmt(r["gm_lower"]), fmt(r["ms"]), fmt(r["bandwidth"]),
                         fmt(r["h_stable"])])
    out.append(_table(["gain", "factor", "value", "closed-loop poles", "PM, continuous (deg)", "GM up, continuous",
                       "GM down, continuous", "Ms, continuous", "bandwidth, continuous (rad/s)", "h_stable (s)"], rows))
    nl = d["nonlinear"]
    out += ["", f"![gain sweeps]({files['gain_sweeps']})", "",
            f"{h2} Linear vs nonlinear ({d['backend']})", "",
            "The scenario started on its reference at steady state, disturbances off; responses are an injected "
            "run minus an uninjected one. Step: a torque step at the plant input of the given size in "
            "acceleration units; error = max over samples of |q_c nonlinear - q_c linear| / step.", ""]
    out.append(_table(["channel", "step", "linear model", "max error / step", "nu: max error / peak",
                       "velocity loop only: max error / step", "velocity loop only: nu error / peak", "saturated"],
                      [[ch, fmt(r["amplitude"]), "whole loop" if r["whole_loop"] else "velocity loop",
                        fmt(r["max_error_ratio"]), fmt(r["nu_error_ratio"]), fmt(r["max_error_ratio_velocity_loop"]),
                        fmt(r["nu_error_ratio_velocity_loop"]), fmt(r["saturated"])] for ch, r in nl["step"].items()]))
    out += ["", f"![linear vs nonlinear steps]({files['steps']})", "",
            "Frequency response of L (as wired) from sinusoidal injections. The linear model (the discrete "
            "whole loop, kinematic law closed, where the reference allows it) gets the same injection from its "
            "equilibrium and goes through the same window and projection; error = measured / linear, same window. "
            "Window bias = the linear model's windowed estimate / its loop gain L(e^{jwh}) (the transient of the "
            "loop's modes in a finite window that starts with the injection); the velocity loop alone for comparison:",
            ""]
    rows = []
    for ch, rs in nl["frequency"].items():
        for r in rs:
            rows.append([ch] + [fmt(r[k]) for k in ("omega", "gain_db_measured", "gain_db_linear", "gain_error_db",
                                                     "phase_deg_measured", "phase_deg_linear", "phase_error_deg",
                                                     "window_bias_db", "window_bias_deg", "gain_db_velocity_loop",
                                                     "phase_deg_velocity_loop")])
    out.append(_table(["channel", "w (rad/s)", "gain meas (dB)", "gain lin (dB)", "error (dB)", "phase meas (deg)",
                       "phase lin (deg)", "error (deg)", "window bias (dB)", "window bias (deg)",
                       "velocity loop only: gain (dB)", "velocity loop only: phase (deg)"], rows))
    out += ["", "Stability around the predicted largest step (torque pulse at t = 0; growth = peak deviation over "
            "the last fifth / first fifth of the run):", ""]
    out.append(_table(["factor", "h (s)", "max abs z (velocity loop)", "max abs z (whole loop)", "growth", "saturated",
                       "final deviation"],
                      [[fmt(r["factor"]), fmt(r["h"]), fmt(r["spectral_radius"]),
                        fmt(r.get("spectral_radius_whole_loop")), fmt(r["growth"]), fmt(r["saturated"]),
                        fmt(r["final_deviation"])] for r in nl["stability"]]))
    out += _real_loop_lines(d, h2)
    out.append("")
    return "\n".join(out)


def _real_loop_lines(d, h2):
    """The section of the real loop: its parameters, margins and noise gains per channel, and their checks."""
    rl, nl = d["real_loop"], d["nonlinear"]
    out = ["", f"{h2} The real loop: speed estimate, measurement delay, actuator lag, noise", "",
           "The velocity loop as the robot runs it, discrete at h (docs/linear-analysis.md, 'The real loop'): the "
           "speeds measured delay.steps samples late (encoders: counts differenced over the step), the torque "
           "applied through the actuator lag, the damped law's speed estimate between them and its calibration as "
           "its factor at the operating point. Noise gains are of white per-sample noise on the measured speed, "
           "torque per wheel; jitter is the RMS of the torque's sample-to-sample difference.", ""]
    rows = []
    for ch in CHANNELS:
        p, m = rl["parameters"][ch], rl[ch]
        given = [fmt(p[k]) for k in ("delay_steps", "actuator_time_constant_s", "encoders", "sensor_scale",
                                     "calibration", "estimator")]
        if not m["stable"]:
            rows.append([ch] + given + [f"UNSTABLE (max abs z {fmt(m['spectral_radius'])})"] + [""] * 10)
            continue
        rows.append([ch] + given + [fmt(m[k]) for k in (
            "pm_deg", "disk_margin", "ms", "mt", "delay_margin_s", "delay_margin_whole_samples", "largest_stable_lag_s",
            "torque_rms_per_noise", "torque_jitter_per_noise", "noise_for_jitter", "quantisation_torque_rms")])
    out.append(_table(["channel", "delay (samples)", "lag (s)", "encoders", "sensor scale", "calibration",
                       "estimator", "PM, discrete (deg)", "disk margin", "Ms", "Mt", "delay margin (s)",
                       "delay margin (whole samples)", "largest stable lag (s)", "torque RMS per noise RMS",
                       "torque jitter per noise RMS",
                       f"noise RMS for a jitter of {fmt(rl['jitter_share'])} tau_max",
                       "torque RMS from encoder quantisation (N.m)"], rows))
    if all(r.get("stable") for r in nl["noise"].values()):
        out += ["", "Speed noise only (ideal encoders on the true geometry, no calibration), through the "
                f"{d['backend']}: the command minus that of the noise-free run, after settling.", ""]
        out.append(_table(["channel", "noise RMS", "samples", "torque RMS predicted", "measured", "jitter predicted",
                           "measured", "jitter measured / predicted"],
                          [[ch] + [fmt(r[k]) for k in ("noise_rms", "samples", "torque_rms_predicted",
                                                       "torque_rms_measured", "torque_jitter_predicted",
                                                       "torque_jitter_measured", "jitter_ratio")]
                           for ch, r in nl["noise"].items()]))
    if nl["margins"]:
        out += ["", "Delay and lag just inside and just outside the margins (a torque pulse at t = 0; growth = peak "
                "deviation of the channel's speed over the last third / the middle third of the run):", ""]
        out.append(_table(["parameter", "value", "channel", "inside", "max abs z", "growth predicted",
                           "growth measured"],
                          [[r["parameter"], fmt(r["value"]), r["channel"], fmt(r["inside"]), fmt(r["spectral_radius"]),
                            fmt(r["growth_predicted"]), fmt(r["growth_measured"])] for r in nl["margins"]]))
    return out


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


# The analysis' matrices are at most 26 x 26: BLAS threads only add overhead, and on a loaded machine their
# waiting for each other made each small solve or eigenvalue call slower by up to 4x (benchmarks/bench_analyze.py).
@threadpool_limits.wrap(limits=1, user_api="blas")
def analyze(scenario="paper-circle", out="results/analysis/paper-circle", quick=False, backend="fmu", laws=None,
            progress=None):
    """Write report.md (each law's verdict first), linear.json and the figures of the analysis into ``out``.

    Every law the scenario asks for (:func:`cosim.linear.laws.laws_of`: its own and those whose gains it
    sets) is analysed and the report puts them side by side; each law's figures go into ``out/<law>/``.

    Parameters
    ----------
    scenario : str or cosim.config.scenario.Scenario
    out : path
    quick : bool
        Fewer sweep points and shorter nonlinear checks.
    backend : {'fmu', 'inprocess'} or callable
        Simulation backend of the nonlinear checks (default: the FMUs, see :func:`resolve_backend`).
    laws : sequence of {'damped', 'paper'}, optional
        The laws to analyse (default those the scenario asks for).
    progress : callable(stage), optional
        Called with the name of each stage of :data:`cosim.linear.summary.STAGES` as it starts.

    Returns
    -------
    dict
        The content of linear.json: {"scenario", "laws": {law: the dict of :func:`compute`}}.
    """
    out = Path(out)
    sc = scenario if isinstance(scenario, scenarios.Scenario) else scenarios.load(scenario)
    named = scenario if isinstance(scenario, str) else sc.name
    ds, text = {}, []
    # the painter's first process imports matplotlib while the first law is analysed; a law's figures are drawn
    # while the next is
    with Painter(preload=(FIGURES,)) as painter:
        for law in laws or laws_of(sc):
            folder = out / law
            folder.mkdir(parents=True, exist_ok=True)
            d, lm = compute(sc, quick=quick, backend=backend, law=law, progress=progress)
            d["verdict"] = verdict.assess(d, named,
                                          law_flag="" if law == sc.controller["law"] else f" --controller {law}")
            if progress is not None:
                progress("figures")
            files = {name: f"{law}/{file}" for name, file in draw_figures(d, lm, folder, painter).items()}
            d["figures"] = files
            ds[law] = d
            text.append(render(d, files, level="##"))
        painter.finish()
    head = [f"# Linear analysis: {sc.name}", "",
            "The kinematic law closed through the error dynamics and the velocity loop (integral sliding mode, "
            "observer, auxiliary system), linearised along the reference and checked against the nonlinear loop "
            f"({next(iter(ds.values()))['backend']}); derivations: docs/linear-analysis.md.", ""]
    (out / "report.md").write_text("\n".join(head + side_by_side(ds) + [""] + text))
    result = {"scenario": sc.name, "laws": ds}
    (out / "linear.json").write_text(json.dumps(_json_safe(result), indent=1) + "\n")
    log.info("wrote %s", out / "report.md")
    return result
